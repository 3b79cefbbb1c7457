#pragma once
// An audit recording: a directory of MCAP files that form a hash chain.
//
//   <dir>/deflash-000001-20261213T204512Z.mcap          closed files, in chain order (index first in the name)
//   <dir>/deflash-000001-20261213T204512Z.mcap.sha256   its SHA-256, in `sha256sum -c` format
//   <dir>/deflash-000002-20261213T214512Z.mcap.active   the file being written; renamed when closed
//
// Every file's first Metadata record, "deflash.audit.chain", holds its index and the name and SHA-256 of
// the file before it: a removed, reordered or edited file breaks the chain, and verify() says where. The
// newest file is protected by its .sha256 alone; verify() prints its digest (the chain head) for the
// operator to keep elsewhere.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "deflash/mcap/mcap.hpp"

namespace deflash::audit {

inline constexpr const char* kChainRecord = "deflash.audit.chain";
inline constexpr const char* kProfile = "deflash";

// Hex SHA-256 of a file's bytes. Throws deflash::Error naming the file.
std::string sha256_of_file(const std::filesystem::path& path);

// One channel of a recording: a topic with its schema.
struct ChannelSpec {
  std::string topic;
  std::string schema_name;       // e.g. "deflash::bus::JobStatus"
  std::string schema_encoding;   // e.g. "omgidl"
  std::string schema_text;
  std::string message_encoding;  // e.g. "cdr"
  mcap::KeyValues metadata;      // e.g. the topic's QoS
};

struct ChainOptions {
  std::filesystem::path directory;
  std::uint64_t max_file_bytes = 1ull << 30;            // rotate once a file reaches this
  std::chrono::seconds max_file_duration{3600};         // ... or has been open this long
  mcap::WriterOptions mcap;                             // chunking and compression
  std::string recorder_id;                              // who writes, kept in each file's chain record
  // Called with each file closed and its SHA-256: the recorder logs them, so that the newest digests also
  // live outside the directory.
  std::function<void(const std::filesystem::path&, const std::string& sha256)> on_closed;
};

// A file that a killed recorder left .active and the next start completed.
struct RecoveredFile {
  std::filesystem::path file;
  mcap::RecoverReport report;
  bool was_complete = false;  // closed but not yet renamed: kept as it was
  bool empty = false;         // cut before its first message: removed
};

// The one-writer lock of a recording directory (flock on <dir>/.lock), held for the object's life.
// Throws deflash::Error if a recorder holds it.
class DirectoryLock {
 public:
  explicit DirectoryLock(const std::filesystem::path& directory);
  ~DirectoryLock();
  DirectoryLock(const DirectoryLock&) = delete;
  DirectoryLock& operator=(const DirectoryLock&) = delete;

 private:
  int fd_ = -1;
};

// Completes a file left `.active`: kept as is if it is a complete MCAP file, else its complete chunks are
// recovered into a new file. Either way it ends under its closed name with its .sha256 beside it, and the
// .active file is gone. A file cut before its first message holds nothing and is removed. The caller holds
// the directory's lock. Returns what was done.
RecoveredFile complete_active_file(const std::filesystem::path& active_file, const mcap::WriterOptions& options);

// Writes the chain: one recorder per directory (an exclusive lock on <dir>/.lock), continuing after the
// newest closed file, after completing any file a killed recorder left .active. Not thread-safe.
class ChainWriter {
 public:
  ChainWriter(ChainOptions options, std::vector<ChannelSpec> channels);
  ~ChainWriter();  // closes the open file; call close() to see errors
  ChainWriter(const ChainWriter&) = delete;
  ChainWriter& operator=(const ChainWriter&) = delete;

  // Writes one message of channel `channel` (an index into the ChannelSpecs), rotating first if due.
  void write(std::size_t channel, std::uint64_t log_time_ns, std::uint64_t publish_time_ns, const std::uint8_t* data,
             std::size_t size);
  // Rotates if the open file is past its size or age: for a recorder whose bus is quiet.
  void rotate_if_due();
  // Closes the open file (digest, rename) and opens the next.
  void rotate();
  // Writes the open chunk out: what a crash can lose is bounded by what arrived since.
  void flush();
  // Closes the open file; no further writes.
  void close();

  const std::vector<RecoveredFile>& recovered() const noexcept { return recovered_; }
  std::vector<std::filesystem::path> closed_files() const { return closed_files_; }
  std::uint64_t messages_written() const noexcept { return messages_written_; }
  std::uint64_t bytes_written() const noexcept { return bytes_written_; }  // message payload bytes

 private:
  struct OpenFile;
  void open_next();
  void close_current();

  ChainOptions options_;
  std::vector<ChannelSpec> channels_;
  std::unique_ptr<DirectoryLock> lock_;
  std::vector<RecoveredFile> recovered_;
  std::vector<std::filesystem::path> closed_files_;
  std::uint64_t next_index_ = 1;
  std::string previous_file_;
  std::string previous_sha256_;
  std::vector<std::uint32_t> sequences_;
  std::unique_ptr<OpenFile> open_;
  std::uint64_t messages_written_ = 0;
  std::uint64_t bytes_written_ = 0;
};

// What verify() found for one file.
struct FileVerdict {
  std::filesystem::path file;
  std::uint64_t index = 0;       // from its chain record; 0 if unreadable
  std::string sha256;            // actual
  std::uint64_t messages = 0;
  std::vector<std::string> problems;  // empty: the file is intact and in its place
};

struct ChainVerdict {
  std::vector<FileVerdict> files;       // closed files in name order
  std::vector<std::string> problems;    // of the directory as a whole (no files, chain start)
  std::vector<std::string> warnings;    // not failures: files still .active
  std::string head_sha256;              // digest of the newest closed file
  bool ok() const noexcept;
};

// Checks every closed file of `directory`: every CRC and the MCAP structure, its digest against its .sha256,
// and the chain: indices consecutive from 1, names agreeing with indices, each file naming its predecessor
// and that predecessor's actual digest. `known_head_sha256`, a digest the recorder logged or verify printed
// earlier, must be the digest of one of the files: otherwise the newest files were removed or replaced,
// which nothing inside the directory can show. Throws deflash::Error only if the directory cannot be read.
ChainVerdict verify(const std::filesystem::path& directory, const std::string& known_head_sha256 = {});

// The closed files of `directory` in chain (name) order.
std::vector<std::filesystem::path> chain_files(const std::filesystem::path& directory);

// What is wrong with any of `files` on its own (MCAP structure and CRCs, digest against its .sha256),
// each problem naming its file; empty when all are intact. Tools that decode recorded samples check this
// first: the decoder is only as safe as the bytes are what was recorded.
std::vector<std::string> integrity_problems(const std::vector<std::filesystem::path>& files);

// The files a command line names: directories stand for their chain files, files for themselves.
std::vector<std::filesystem::path> recording_files(const std::vector<std::filesystem::path>& paths);

// Reads `files` in order and hands every message to `on_message` with its channel's topic. A file that is
// damaged is read up to the damage; its problems are returned, each prefixed with the file's name.
using MessageCallback = std::function<void(const std::string& topic, const mcap::MessageView& message)>;
std::vector<std::string> read_recording(const std::vector<std::filesystem::path>& files, const MessageCallback& on_message);

}  // namespace deflash::audit
