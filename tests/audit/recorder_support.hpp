#pragma once
// A recorder process on a bus of the test's own, the test's participant on that bus, and what the audit
// tests need to check a recording.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "deflash/dds/entity.hpp"
#include "deflash/mcap/mcap.hpp"
#include "process.hpp"

namespace deflash::testing {

// A bus isolated from every other test (own domain and discovery tag) on loopback.
struct TestBus {
  TestBus();
  int domain;
  std::string config;
  dds::Domain dds_domain;
  dds::Participant participant;
};

// deflash-recorder record --dir DIR on `bus`, ready when constructed.
class RecorderProcess {
 public:
  RecorderProcess(const TestBus& bus, const std::filesystem::path& dir, const std::filesystem::path& work_dir,
                  const std::vector<std::string>& flags = {});
  int stop();  // SIGTERM; the exit code
  void kill();  // SIGKILL
  std::string log() const { return process_->log_text(); }

 private:
  std::unique_ptr<ChildProcess> process_;
};

// Runs a tool (argv[0] a path) to completion; stdout+stderr into `output`. The exit code.
int run_tool(const std::vector<std::string>& argv, const std::filesystem::path& log, std::string* output,
             std::chrono::seconds timeout = std::chrono::seconds(300));

// Every message of the files with its channel's topic, copied.
struct RecordedMessage {
  std::string topic;
  std::uint32_t sequence;
  std::uint64_t log_time_ns, publish_time_ns;
  std::vector<std::uint8_t> cdr;
};
std::vector<RecordedMessage> read_messages(const std::vector<std::filesystem::path>& files);

// FNV-1a 64 of bytes, as hex: what the independent reader prints for byte sequences.
std::string fnv1a64(const std::uint8_t* data, std::size_t size);

std::string read_text(const std::filesystem::path& file);

}  // namespace deflash::testing
