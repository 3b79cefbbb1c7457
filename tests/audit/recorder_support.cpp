#include "recorder_support.hpp"

#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iterator>
#include <thread>

#include "cell_harness.hpp"
#include "deflash/audit/chain.hpp"

namespace deflash::testing {
namespace fs = std::filesystem;

namespace {
int next_domain() {
  static int buses = 0;
  // Domains 100..227 by pid and count, offset from the cell harness's so the two rarely coincide (and the
  // tag separates them when they do).
  return 100 + int((static_cast<unsigned long>(getpid()) * 8UL + 64 + static_cast<unsigned long>(buses++)) % 128UL);
}
}  // namespace

TestBus::TestBus()
    : domain(next_domain()),
      config("file://" + (source_dir() / "deploy/cyclonedds/loopback.xml").string() + ",<Discovery><Tag>deflash-audit-test-" +
             std::to_string(getpid()) + "-" + std::to_string(domain) + "</Tag></Discovery>"),
      dds_domain(domain, config),
      participant(dds_domain.id()) {}

RecorderProcess::RecorderProcess(const TestBus& bus, const fs::path& dir, const fs::path& work_dir,
                                 const std::vector<std::string>& flags) {
  fs::create_directories(work_dir);
  const fs::path ready = work_dir / "recorder.ready";
  fs::remove(ready);
  std::vector<std::string> argv = {tool_exe("deflash-recorder").string(), "record", "--dir", dir.string(), "--domain",
                                   std::to_string(bus.domain), "--bus-config", bus.config, "--ready-file", ready.string()};
  argv.insert(argv.end(), flags.begin(), flags.end());
  static int started = 0;
  process_ = std::make_unique<ChildProcess>(argv, work_dir / ("recorder-" + std::to_string(++started) + ".log"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (!fs::exists(ready) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  EXPECT_TRUE(fs::exists(ready)) << "the recorder did not become ready:\n" << process_->log_text();
}

int RecorderProcess::stop() {
  ::kill(process_->pid(), SIGTERM);
  return process_->wait(std::chrono::seconds(120));
}

void RecorderProcess::kill() {
  ::kill(process_->pid(), SIGKILL);
  (void)process_->wait(std::chrono::seconds(30));
}

int run_tool(const std::vector<std::string>& argv, const fs::path& log, std::string* output, std::chrono::seconds timeout) {
  ChildProcess process(argv, log);
  const int code = process.wait(timeout);
  if (output) *output = process.log_text();
  return code;
}

std::vector<RecordedMessage> read_messages(const std::vector<fs::path>& files) {
  std::vector<RecordedMessage> messages;
  const std::vector<std::string> problems =
      audit::read_recording(files, [&](const std::string& topic, const mcap::MessageView& m) {
        messages.push_back({topic, m.sequence, m.log_time_ns, m.publish_time_ns,
                            std::vector<std::uint8_t>(m.data, m.data + m.size)});
      });
  for (const std::string& problem : problems) ADD_FAILURE() << problem;
  return messages;
}

std::string fnv1a64(const std::uint8_t* data, std::size_t size) {
  std::uint64_t hash = 0xcbf29ce484222325ull;
  for (std::size_t i = 0; i < size; ++i) {
    hash ^= data[i];
    hash *= 0x100000001b3ull;
  }
  char text[17];
  std::snprintf(text, sizeof text, "%016llx", static_cast<unsigned long long>(hash));
  return text;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

}  // namespace deflash::testing
