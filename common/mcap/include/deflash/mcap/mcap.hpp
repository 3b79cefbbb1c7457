#pragma once
// MCAP (https://mcap.dev/spec), the recording format robotics tools read: Foxglove, the `mcap` CLI, ROS 2
// bags. One job, done plainly: write a well-formed, indexed, zstd-chunked file; read one back record by
// record, checking every CRC; recover the complete chunks of a file whose writer died.
//
//   mcap::Writer writer(path, {});
//   const auto schema = writer.add_schema("deflash::bus::JobStatus", "omgidl", idl_text);
//   const auto channel = writer.add_channel(schema, "deflash_job_status", "cdr", {{"qos", "..."}});
//   writer.write({channel, sequence, log_time_ns, publish_time_ns, bytes});
//   writer.close();                      // summary, footer: only now is the file complete
//
// Layout written: magic, Header, then in the data section every Schema, Channel and Metadata record outside
// chunks (each written as it is added, before any chunk that uses it, so that a cut file still has them),
// Chunks (zstd, CRC-32 of the uncompressed records) each followed by its Message Index records, Data End
// (CRC of the data section); then the summary (Schemas, Channels, Statistics, Metadata Index, Chunk Indexes,
// Summary Offsets), Footer (summary CRC) and magic. Times are ns since the Unix epoch.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace deflash::mcap {

using KeyValues = std::map<std::string, std::string>;

struct Schema {
  std::uint16_t id = 0;  // 1.. (0 means "no schema" in MCAP)
  std::string name;      // e.g. the type's fully qualified name
  std::string encoding;  // e.g. "omgidl"
  std::vector<std::uint8_t> data;
};

struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;
  std::string topic;
  std::string message_encoding;  // e.g. "cdr"
  KeyValues metadata;
};

struct Metadata {
  std::string name;
  KeyValues entries;
};

// A message as handed to the writer or to a reader's callback. `data` points into the caller's (writer) or
// the reader's (callback) memory and is valid only for the call.
struct MessageView {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0;
  std::uint64_t publish_time_ns = 0;
  const std::uint8_t* data = nullptr;
  std::size_t size = 0;
};

struct Statistics {
  std::uint64_t message_count = 0;
  std::uint16_t schema_count = 0;
  std::uint32_t channel_count = 0;
  std::uint32_t attachment_count = 0;
  std::uint32_t metadata_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_time_ns = 0;  // 0 when there are no messages
  std::uint64_t message_end_time_ns = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

enum class Compression { zstd, none };

struct WriterOptions {
  std::string profile;                    // MCAP header profile; "" = none
  std::string library = "deflash";        // MCAP header library
  std::size_t chunk_size_bytes = 4u << 20;  // a chunk is closed once its uncompressed records reach this
  Compression compression = Compression::zstd;  // of chunks; none stores the records as they are
  int zstd_level = 1;                     // zstd's levels; negative = faster, less compression
  int zstd_workers = 0;                   // zstd's multithreaded compression; 0 = in the calling thread
  bool sync_on_close = true;              // fsync before close() returns
};

// Writes one MCAP file. Every failure throws deflash::Error naming the file and what failed. Not thread-safe.
class Writer {
 public:
  // Creates (truncates) `path` and writes the magic and the Header.
  Writer(std::string path, WriterOptions options);
  // Closes the file if close() was not called; errors are swallowed here, so call close() to see them.
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Each returns the new record's id (1, 2, ...). A channel's schema must have been added (or be 0).
  std::uint16_t add_schema(const std::string& name, const std::string& encoding, const std::vector<std::uint8_t>& data);
  std::uint16_t add_channel(std::uint16_t schema_id, const std::string& topic, const std::string& message_encoding,
                            const KeyValues& metadata);
  // A Metadata record in the data section (outside chunks), indexed in the summary.
  void add_metadata(const Metadata& metadata);

  // Appends a message to the open chunk; closes the chunk when it reaches chunk_size_bytes. The channel must
  // have been added.
  void write(const MessageView& message);
  // Compresses and writes the open chunk now (no-op if empty): bounds what a crash can lose.
  void flush_chunk();
  // Writes the last chunk, Data End, summary, Footer and magic, then closes (and fsyncs) the file.
  void close();

  const std::string& path() const noexcept { return path_; }
  // Bytes in the file so far plus the open chunk's uncompressed records: what rotation by size compares.
  std::uint64_t size_bytes() const noexcept;
  const Statistics& statistics() const noexcept { return statistics_; }
  bool closed() const noexcept { return closed_; }

 private:
  struct Impl;
  std::string path_;
  WriterOptions options_;
  Statistics statistics_;
  bool closed_ = false;
  std::unique_ptr<Impl> impl_;
};

// What reading a file found. A file is `complete` when it ends with a valid summary, Footer and magic and
// every CRC matched; `problems` then is empty. Otherwise `problems` says what is wrong and where (byte
// offsets), and `recoverable_end` is the offset after the last record that was whole and correct.
struct ReadReport {
  bool complete = false;
  std::vector<std::string> problems;
  std::uint64_t file_size = 0;
  std::uint64_t recoverable_end = 0;
  std::size_t chunks = 0;            // whole, CRC-correct chunks read
  std::uint64_t messages = 0;        // messages delivered to on_message
  std::optional<Statistics> summary_statistics;  // from the summary, when present and valid
  std::string profile;
  std::string library;
};

// Callbacks for read(); any may be empty. Schemas, channels and metadata are delivered in file order, the
// data section's before the summary's copies, and each id only once.
struct ReadCallbacks {
  std::function<void(const Schema&)> on_schema;
  std::function<void(const Channel&)> on_channel;
  std::function<void(const Metadata&)> on_metadata;
  std::function<void(const MessageView&)> on_message;
};

// Reads `path` front to back: every record's framing, every chunk's CRC and decompression, the Data End's
// data-section CRC, the summary's CRC, the Footer and the closing magic, and that the summary's statistics
// agree with what was read. Stops at the first framing or CRC error (recorded in the report); a chunk with a
// wrong CRC delivers none of its messages. Throws deflash::Error only when the file cannot be opened or
// does not start with the MCAP magic.
ReadReport read(const std::string& path, const ReadCallbacks& callbacks);

// What recover() did.
struct RecoverReport {
  std::size_t chunks = 0;        // complete chunks carried over
  std::uint64_t messages = 0;    // messages in them
  std::uint64_t bytes_dropped = 0;  // input bytes after the last complete record
  std::vector<std::string> problems;  // what read() found in the input
};

// Writes to `output_path` a complete file holding every schema, channel and metadata record and every message
// of every complete, CRC-correct chunk of `input_path` (typically a file whose writer was killed), with the
// same header profile and library. Throws deflash::Error if the input is not MCAP or the output cannot be
// written.
RecoverReport recover(const std::string& input_path, const std::string& output_path, const WriterOptions& options);

}  // namespace deflash::mcap
