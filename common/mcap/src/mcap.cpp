// MCAP writer, linear reader and recovery; mcap.hpp describes the layout written and what read() checks.
#include "deflash/mcap/mcap.hpp"

#include <sys/stat.h>
#include <unistd.h>
#include <isa-l/crc.h>
#include <zstd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iterator>
#include <limits>
#include <new>
#include <set>
#include <utility>

#include "deflash/core/error.hpp"

namespace deflash::mcap {
namespace {

using Bytes = std::vector<std::uint8_t>;

constexpr std::uint8_t kMagic[8] = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};
constexpr std::uint64_t kRecordHeaderSize = 9;     // opcode u8 + content length u64
constexpr std::uint64_t kMessageFieldsSize = 22;   // channel_id, sequence, log_time, publish_time
constexpr std::uint64_t kFooterContentSize = 20;   // summary_start, summary_offset_start, summary_crc
const std::string kCompression = "zstd";
const std::string kNoCompression;  // MCAP: records stored as they are

enum Opcode : std::uint8_t {
  kHeader = 0x01, kFooter = 0x02, kSchema = 0x03, kChannel = 0x04, kMessage = 0x05, kChunk = 0x06,
  kMessageIndex = 0x07, kChunkIndex = 0x08, kAttachment = 0x09, kStatistics = 0x0B, kMetadata = 0x0C,
  kMetadataIndex = 0x0D, kSummaryOffset = 0x0E, kDataEnd = 0x0F,
};

std::string record_name(std::uint8_t opcode) {
  static const char* const names[] = {"record 0x00", "header",   "footer",           "schema",
                                      "channel",     "message",  "chunk",            "message index",
                                      "chunk index", "attachment", "attachment index", "statistics",
                                      "metadata",    "metadata index", "summary offset", "data end"};
  if (opcode < std::size(names)) return names[opcode];
  char text[16];
  std::snprintf(text, sizeof text, "record 0x%02x", opcode);
  return text;
}

std::string hex32(std::uint32_t value) {
  char text[16];
  std::snprintf(text, sizeof text, "0x%08x", value);
  return text;
}

// MCAP's CRC-32 is zlib's (reflected IEEE). ISA-L's carry-less-multiply version computes the same value
// about four times faster than zlib 1.2.13 here; every recorded byte passes through it twice on writing
// (chunk and data-section CRCs) and twice on reading.
std::uint32_t crc_update(std::uint32_t crc, const void* data, std::size_t size) {
  return crc32_gzip_refl(crc, static_cast<const unsigned char*>(data), size);
}

[[noreturn]] void fail_with_errno(const std::string& path, const std::string& what) {
  throw Error(path + ": " + what + ": " + std::strerror(errno));
}

struct FileClose {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using FilePtr = std::unique_ptr<std::FILE, FileClose>;

// ---- Encoding: records are built in place, their length patched in when their content is complete. ----

template <typename T>
void put_le(Bytes& out, T value) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<std::uint8_t>(value >> (8 * i)));
}
template <typename T>
void patch_le(Bytes& out, std::size_t at, T value) {
  for (std::size_t i = 0; i < sizeof(T); ++i) out[at + i] = static_cast<std::uint8_t>(value >> (8 * i));
}
void put_u16(Bytes& out, std::uint16_t value) { put_le(out, value); }
void put_u32(Bytes& out, std::uint32_t value) { put_le(out, value); }
void put_u64(Bytes& out, std::uint64_t value) { put_le(out, value); }
void put_bytes(Bytes& out, const void* data, std::size_t size) {
  const auto* bytes = static_cast<const std::uint8_t*>(data);
  out.insert(out.end(), bytes, bytes + size);
}

std::uint32_t length_u32(std::size_t size) {
  require(size <= std::numeric_limits<std::uint32_t>::max(),
          "MCAP: a field of " + std::to_string(size) + " bytes exceeds the 4 GiB its uint32 length allows");
  return static_cast<std::uint32_t>(size);
}

void put_string(Bytes& out, const std::string& text) {
  put_u32(out, length_u32(text.size()));
  put_bytes(out, text.data(), text.size());
}

// Arrays and maps carry their byte length first: reserve it, fill in the entries, then patch it.
std::size_t open_u32_length(Bytes& out) {
  out.resize(out.size() + 4);
  return out.size();
}
void close_u32_length(Bytes& out, std::size_t entries_start) {
  patch_le(out, entries_start - 4, length_u32(out.size() - entries_start));
}

std::size_t open_record(Bytes& out, Opcode opcode) {
  out.push_back(opcode);
  out.resize(out.size() + 8);
  return out.size();
}
void close_record(Bytes& out, std::size_t content_start) {
  patch_le<std::uint64_t>(out, content_start - 8, out.size() - content_start);
}

void put_key_values(Bytes& out, const KeyValues& map) {
  const auto start = open_u32_length(out);
  for (const auto& [key, value] : map) {
    put_string(out, key);
    put_string(out, value);
  }
  close_u32_length(out, start);
}

void put_schema_record(Bytes& out, const Schema& schema) {
  const auto start = open_record(out, kSchema);
  put_u16(out, schema.id);
  put_string(out, schema.name);
  put_string(out, schema.encoding);
  put_u32(out, length_u32(schema.data.size()));
  put_bytes(out, schema.data.data(), schema.data.size());
  close_record(out, start);
}

void put_channel_record(Bytes& out, const Channel& channel) {
  const auto start = open_record(out, kChannel);
  put_u16(out, channel.id);
  put_u16(out, channel.schema_id);
  put_string(out, channel.topic);
  put_string(out, channel.message_encoding);
  put_key_values(out, channel.metadata);
  close_record(out, start);
}

void put_statistics_record(Bytes& out, const Statistics& statistics) {
  const auto start = open_record(out, kStatistics);
  put_u64(out, statistics.message_count);
  put_u16(out, statistics.schema_count);
  put_u32(out, statistics.channel_count);
  put_u32(out, statistics.attachment_count);
  put_u32(out, statistics.metadata_count);
  put_u32(out, statistics.chunk_count);
  put_u64(out, statistics.message_start_time_ns);
  put_u64(out, statistics.message_end_time_ns);
  const auto counts = open_u32_length(out);
  for (const auto& [channel, count] : statistics.channel_message_counts) {
    put_u16(out, channel);
    put_u64(out, count);
  }
  close_u32_length(out, counts);
  close_record(out, start);
}

void put_summary_offset_record(Bytes& out, Opcode group, std::uint64_t start, std::uint64_t length) {
  const auto content = open_record(out, kSummaryOffset);
  out.push_back(group);
  put_u64(out, start);
  put_u64(out, length);
  close_record(out, content);
}

// ---- Decoding: a Cursor over one record's content; running out of bytes is a Malformed record. ----

struct Malformed {
  std::string what;
};

class Cursor {
 public:
  Cursor(const std::uint8_t* data, std::uint64_t size) : data_(data), size_(size) {}
  explicit Cursor(const Bytes& bytes) : Cursor(bytes.data(), bytes.size()) {}

  std::uint64_t left() const { return size_ - position_; }
  const std::uint8_t* take(std::uint64_t count, const char* field) {
    if (count > left())
      throw Malformed{std::string(field) + " needs " + std::to_string(count) + " bytes, " +
                      std::to_string(left()) + " are left"};
    const auto* at = data_ + position_;
    position_ += count;
    return at;
  }
  template <typename T>
  T le(const char* field) {
    const auto* bytes = take(sizeof(T), field);
    T value = 0;
    for (std::size_t i = 0; i < sizeof(T); ++i) value = static_cast<T>(value | static_cast<T>(T{bytes[i]} << (8 * i)));
    return value;
  }
  std::uint8_t u8(const char* field) { return le<std::uint8_t>(field); }
  std::uint16_t u16(const char* field) { return le<std::uint16_t>(field); }
  std::uint32_t u32(const char* field) { return le<std::uint32_t>(field); }
  std::uint64_t u64(const char* field) { return le<std::uint64_t>(field); }
  std::string string(const char* field) {
    const auto size = u32(field);
    const auto* bytes = take(size, field);
    return std::string(reinterpret_cast<const char*>(bytes), size);
  }
  Cursor prefixed(const char* field) {  // the entries of a uint32-length-prefixed array or map
    const auto size = u32(field);
    return Cursor(take(size, field), size);
  }

 private:
  const std::uint8_t* data_;
  std::uint64_t size_;
  std::uint64_t position_ = 0;
};

KeyValues parse_key_values(Cursor map) {
  KeyValues result;
  while (map.left() > 0) {
    auto key = map.string("map key");
    result[std::move(key)] = map.string("map value");
  }
  return result;
}

Schema parse_schema(Cursor content) {
  Schema schema;
  schema.id = content.u16("schema id");
  schema.name = content.string("schema name");
  schema.encoding = content.string("schema encoding");
  const auto size = content.u32("schema data");
  const auto* data = content.take(size, "schema data");
  schema.data.assign(data, data + size);
  return schema;
}

Channel parse_channel(Cursor content) {
  Channel channel;
  channel.id = content.u16("channel id");
  channel.schema_id = content.u16("channel schema_id");
  channel.topic = content.string("channel topic");
  channel.message_encoding = content.string("channel message_encoding");
  channel.metadata = parse_key_values(content.prefixed("channel metadata"));
  return channel;
}

Metadata parse_metadata(Cursor content) {
  Metadata metadata;
  metadata.name = content.string("metadata name");
  metadata.entries = parse_key_values(content.prefixed("metadata entries"));
  return metadata;
}

Statistics parse_statistics(Cursor content) {
  Statistics statistics;
  statistics.message_count = content.u64("message_count");
  statistics.schema_count = content.u16("schema_count");
  statistics.channel_count = content.u32("channel_count");
  statistics.attachment_count = content.u32("attachment_count");
  statistics.metadata_count = content.u32("metadata_count");
  statistics.chunk_count = content.u32("chunk_count");
  statistics.message_start_time_ns = content.u64("message_start_time");
  statistics.message_end_time_ns = content.u64("message_end_time");
  auto counts = content.prefixed("channel_message_counts");
  while (counts.left() > 0) {
    const auto channel = counts.u16("channel_message_counts");
    statistics.channel_message_counts[channel] = counts.u64("channel_message_counts");
  }
  return statistics;
}

MessageView parse_message(const std::uint8_t* content, std::uint64_t size) {
  Cursor fields(content, size);
  MessageView message;
  message.channel_id = fields.u16("message channel_id");
  message.sequence = fields.u32("message sequence");
  message.log_time_ns = fields.u64("message log_time");
  message.publish_time_ns = fields.u64("message publish_time");
  message.data = content + kMessageFieldsSize;
  message.size = size - kMessageFieldsSize;
  return message;
}

struct ChunkFields {
  std::uint64_t uncompressed_size = 0;
  std::uint32_t uncompressed_crc = 0;
  std::string compression;
  const std::uint8_t* records = nullptr;  // compressed, inside the record's content
  std::uint64_t records_size = 0;
};

ChunkFields parse_chunk(Cursor content) {
  ChunkFields chunk;
  content.u64("message_start_time");
  content.u64("message_end_time");
  chunk.uncompressed_size = content.u64("uncompressed_size");
  chunk.uncompressed_crc = content.u32("uncompressed_crc");
  chunk.compression = content.string("compression");
  chunk.records_size = content.u64("records length");
  chunk.records = content.take(chunk.records_size, "records");
  return chunk;
}

// Calls visit(opcode, content, size) for each record of a chunk's uncompressed records.
template <typename Visit>
void for_each_record(const Bytes& records, Visit&& visit) {
  Cursor cursor(records);
  while (cursor.left() > 0) {
    const auto offset = records.size() - cursor.left();
    if (cursor.left() < kRecordHeaderSize)
      throw Malformed{"a record header at uncompressed offset " + std::to_string(offset) + " is cut short"};
    const auto opcode = cursor.u8("opcode");
    const auto size = cursor.u64("length");
    if (size > cursor.left())
      throw Malformed{record_name(opcode) + " at uncompressed offset " + std::to_string(offset) +
                      " runs past the chunk's records"};
    visit(opcode, cursor.take(size, "record"), size);
  }
}

// ---- Files: every byte passes through a running CRC-32, which is what Data End and the Footer carry. ----

class OutputFile {
 public:
  explicit OutputFile(std::string path) : path_(std::move(path)), file_(std::fopen(path_.c_str(), "wbe")) {
    if (!file_) fail_with_errno(path_, "cannot create");
  }
  void write(const void* data, std::size_t size) {
    if (std::fwrite(data, 1, size, file_.get()) != size) fail_with_errno(path_, "cannot write");
    crc_ = crc_update(crc_, data, size);
    offset_ += size;
  }
  void write(const Bytes& bytes) { write(bytes.data(), bytes.size()); }
  // To the kernel, not to the disk: what a killed process has written then survives it.
  void flush() {
    if (std::fflush(file_.get()) != 0) fail_with_errno(path_, "cannot write");
  }
  void close(bool sync) {
    flush();
    if (sync && ::fsync(::fileno(file_.get())) != 0) fail_with_errno(path_, "cannot sync");
    if (std::fclose(file_.release()) != 0) fail_with_errno(path_, "cannot close");
  }
  std::uint64_t offset() const { return offset_; }
  std::uint32_t crc() const { return crc_; }
  void restart_crc() { crc_ = 0; }

 private:
  std::string path_;
  FilePtr file_;
  std::uint64_t offset_ = 0;
  std::uint32_t crc_ = 0;
};

class InputFile {
 public:
  explicit InputFile(const std::string& path) : file_(std::fopen(path.c_str(), "rbe")) {
    if (!file_) fail_with_errno(path, "cannot open");
    struct stat info {};
    if (::fstat(::fileno(file_.get()), &info) != 0) fail_with_errno(path, "cannot stat");
    size_ = static_cast<std::uint64_t>(info.st_size);
  }
  std::uint64_t size() const { return size_; }
  std::uint64_t offset() const { return offset_; }
  std::uint64_t left() const { return size_ - offset_; }
  std::uint32_t crc() const { return crc_; }
  void restart_crc() { crc_ = 0; }

  // False when the file ends early or reading fails (the file shrank, or an I/O error).
  bool read(std::uint8_t* out, std::uint64_t count) {
    if (std::fread(out, 1, count, file_.get()) != count) return false;
    crc_ = crc_update(crc_, out, count);
    offset_ += count;
    return true;
  }
  bool read(Bytes& out, std::uint64_t count) {
    out.resize(count);
    return read(out.data(), count);
  }
  // Reads rather than seeks: the CRCs cover the records read() does not look into.
  bool skip(std::uint64_t count) {
    std::uint8_t block[64 * 1024];
    while (count > 0) {
      const auto step = std::min<std::uint64_t>(count, sizeof block);
      if (!read(block, step)) return false;
      count -= step;
    }
    return true;
  }

 private:
  FilePtr file_;
  std::uint64_t size_ = 0;
  std::uint64_t offset_ = 0;
  std::uint32_t crc_ = 0;
};

struct ZstdFree {
  void operator()(ZSTD_CCtx* context) const { ZSTD_freeCCtx(context); }
  void operator()(ZSTD_DCtx* context) const { ZSTD_freeDCtx(context); }
};

// ---- The linear reader. ----

struct RecordStart {
  std::uint8_t opcode = 0;
  std::uint64_t offset = 0;
  std::uint64_t length = 0;
  std::uint32_t crc_before = 0;  // the running CRC of everything before the record
};

struct SummaryGroup {
  std::uint64_t start = 0;
  std::uint64_t length = 0;
};

class LinearReader {
 public:
  LinearReader(const std::string& path, const ReadCallbacks& callbacks)
      : file_(path), callbacks_(callbacks), zstd_(ZSTD_createDCtx()) {
    require(zstd_ != nullptr, path + ": cannot create a zstd decompression context");
    std::uint8_t magic[sizeof kMagic] = {};
    require(file_.read(magic, sizeof magic) && std::memcmp(magic, kMagic, sizeof magic) == 0,
            path + ": not an MCAP file (it does not start with the MCAP magic)");
    report_.file_size = file_.size();
    report_.recoverable_end = file_.offset();
  }

  // The Header record, first after the magic: profile and library.
  bool read_header() {
    const auto record = next_record("the header");
    if (!record) return false;
    if (record->opcode != kHeader) return problem(where(*record) + ": the first record is not a header");
    if (!load(*record)) return false;
    return parse(*record, [&] {
      Cursor content(content_);
      report_.profile = content.string("header profile");
      report_.library = content.string("header library");
    });
  }

  ReadReport run() {
    if (read_header() && read_data_section() && read_summary()) compare_statistics();
    report_.complete = report_.problems.empty();
    return std::move(report_);
  }

  const ReadReport& report() const { return report_; }

 private:
  bool problem(std::string text) {
    report_.problems.push_back(std::move(text));
    return false;
  }
  std::optional<RecordStart> no_record(std::string text) {
    problem(std::move(text));
    return std::nullopt;
  }
  static std::string where(const RecordStart& record) {
    return record_name(record.opcode) + " at byte " + std::to_string(record.offset);
  }

  // The next record's opcode and length, checked to fit the file; `missing` names what a clean end lacks.
  std::optional<RecordStart> next_record(const char* missing) {
    RecordStart record;
    record.offset = file_.offset();
    record.crc_before = file_.crc();
    const auto at = std::to_string(record.offset);
    if (file_.left() == 0) return no_record("file ends at byte " + at + " without " + missing);
    if (file_.left() < kRecordHeaderSize)
      return no_record("record at byte " + at + ": cut short, " + std::to_string(file_.left()) + " bytes left");
    std::uint8_t header[kRecordHeaderSize];
    if (!file_.read(header, sizeof header)) return no_record("record at byte " + at + ": cannot read");
    Cursor fields(header, sizeof header);
    record.opcode = fields.u8("opcode");
    record.length = fields.u64("length");
    if (record.length > file_.left())
      return no_record(where(record) + ": length " + std::to_string(record.length) +
                       " runs past the end of the file (" + std::to_string(file_.size()) + " bytes)");
    return record;
  }
  bool load(const RecordStart& record) {
    return file_.read(content_, record.length) || problem(where(record) + ": cannot read");
  }
  bool skip(const RecordStart& record) {
    return file_.skip(record.length) || problem(where(record) + ": cannot read");
  }
  template <typename Parse>
  bool parse(const RecordStart& record, Parse&& parse_content) {
    try {
      parse_content();
      return true;
    } catch (const Malformed& malformed) {
      return problem(where(record) + ": malformed, " + malformed.what);
    }
  }

  void deliver_schema(const Schema& schema) {
    if (schema.id != 0 && schema_ids_.insert(schema.id).second && callbacks_.on_schema) callbacks_.on_schema(schema);
  }
  void deliver_channel(const Channel& channel) {
    if (channel_ids_.insert(channel.id).second && callbacks_.on_channel) callbacks_.on_channel(channel);
  }
  void deliver_message(const MessageView& message) {
    if (report_.messages == 0 || message.log_time_ns < start_time_) start_time_ = message.log_time_ns;
    if (report_.messages == 0 || message.log_time_ns > end_time_) end_time_ = message.log_time_ns;
    ++report_.messages;
    ++channel_message_counts_[message.channel_id];
    if (callbacks_.on_message) callbacks_.on_message(message);
  }

  bool read_data_section() {
    for (;;) {
      const auto record = next_record("a data end record");
      if (!record) return false;
      if (record->opcode == kFooter) return problem(where(*record) + ": the data section has no data end record");
      if (!read_data_record(*record)) return false;
      report_.recoverable_end = file_.offset();
      if (record->opcode == kDataEnd) return true;
    }
  }

  bool read_data_record(const RecordStart& record) {
    switch (record.opcode) {
      case kSchema:
        return load(record) && parse(record, [&] { deliver_schema(parse_schema(Cursor(content_))); });
      case kChannel:
        return load(record) && parse(record, [&] { deliver_channel(parse_channel(Cursor(content_))); });
      case kMetadata:
        return load(record) && parse(record, [&] {
                 const auto metadata = parse_metadata(Cursor(content_));
                 ++metadata_count_;
                 if (callbacks_.on_metadata) callbacks_.on_metadata(metadata);
               });
      case kMessage:
        return load(record) && parse(record, [&] { deliver_message(parse_message(content_.data(), content_.size())); });
      case kChunk:
        return load(record) && read_chunk(record);
      case kDataEnd:
        return load(record) && read_data_end(record);
      case kAttachment:
        ++attachment_count_;
        return skip(record);
      default:  // Message Index, and records this reader has no use for
        return skip(record);
    }
  }

  bool read_data_end(const RecordStart& record) {
    std::uint32_t stated = 0;
    if (!parse(record, [&] { stated = Cursor(content_).u32("data_section_crc"); })) return false;
    return stated == 0 || stated == record.crc_before ||
           problem(where(record) + ": data section CRC " + hex32(stated) + ", computed " + hex32(record.crc_before) +
                   " (content changed)");
  }

  bool read_chunk(const RecordStart& record) {
    ChunkFields chunk;
    return parse(record, [&] { chunk = parse_chunk(Cursor(content_)); }) && decompress(record, chunk) &&
           check_chunk_crc(record, chunk.uncompressed_crc) && deliver_chunk(record);
  }

  bool decompress(const RecordStart& record, const ChunkFields& chunk) {
    if (chunk.compression.empty()) {
      if (chunk.records_size != chunk.uncompressed_size)
        return problem(where(record) + ": uncompressed records of " + std::to_string(chunk.records_size) +
                       " bytes, the header says " + std::to_string(chunk.uncompressed_size));
      chunk_records_.assign(chunk.records, chunk.records + chunk.records_size);
      return true;
    }
    if (chunk.compression != kCompression)
      return problem(where(record) + ": compression '" + chunk.compression + "' is not supported (only zstd)");
    // A single frame states its size: a damaged uncompressed_size must not decide how much memory is allocated.
    if (ZSTD_findFrameCompressedSize(chunk.records, chunk.records_size) == chunk.records_size) {
      const auto frame_size = ZSTD_getFrameContentSize(chunk.records, chunk.records_size);
      if (frame_size != ZSTD_CONTENTSIZE_UNKNOWN && frame_size != chunk.uncompressed_size)
        return problem(where(record) + ": uncompressed_size " + std::to_string(chunk.uncompressed_size) +
                       ", but the zstd frame holds " + std::to_string(frame_size) + " bytes");
    }
    try {
      chunk_records_.resize(chunk.uncompressed_size);
    } catch (const std::bad_alloc&) {
      return problem(where(record) + ": cannot allocate " + std::to_string(chunk.uncompressed_size) + " bytes");
    }
    const auto size = ZSTD_decompressDCtx(zstd_.get(), chunk_records_.data(), chunk_records_.size(), chunk.records,
                                          chunk.records_size);
    if (ZSTD_isError(size)) return problem(where(record) + ": zstd: " + ZSTD_getErrorName(size));
    if (size != chunk.uncompressed_size)
      return problem(where(record) + ": decompressed to " + std::to_string(size) + " bytes, the header says " +
                     std::to_string(chunk.uncompressed_size));
    return true;
  }

  bool check_chunk_crc(const RecordStart& record, std::uint32_t stated) {
    if (stated == 0) return true;  // 0: the writer did not compute it
    const auto computed = crc_update(0, chunk_records_.data(), chunk_records_.size());
    return computed == stated ||
           problem(where(record) + ": CRC " + hex32(stated) + ", computed " + hex32(computed) + " (content changed)");
  }

  // A chunk is delivered whole or not at all: its records are all parsed before the first is delivered.
  bool deliver_chunk(const RecordStart& record) {
    const auto ok = parse(record, [&] {
      for_each_record(chunk_records_, [](std::uint8_t opcode, const std::uint8_t* content, std::uint64_t size) {
        if (opcode == kSchema) parse_schema(Cursor(content, size));
        if (opcode == kChannel) parse_channel(Cursor(content, size));
        if (opcode == kMessage) parse_message(content, size);
      });
    });
    if (!ok) return false;
    for_each_record(chunk_records_, [&](std::uint8_t opcode, const std::uint8_t* content, std::uint64_t size) {
      if (opcode == kSchema) deliver_schema(parse_schema(Cursor(content, size)));
      if (opcode == kChannel) deliver_channel(parse_channel(Cursor(content, size)));
      if (opcode == kMessage) deliver_message(parse_message(content, size));
    });
    ++report_.chunks;
    return true;
  }

  bool read_summary() {
    file_.restart_crc();  // the summary CRC covers the summary and the footer, not the data section
    for (;;) {
      const auto record = next_record("a footer");
      if (!record) return false;
      if (record->opcode == kFooter) return read_footer(*record);
      if (summary_start_ == 0) summary_start_ = record->offset;
      if (record->opcode == kSummaryOffset && summary_offset_start_ == 0) summary_offset_start_ = record->offset;
      if (record->opcode != kSummaryOffset) {
        auto& group = groups_seen_[record->opcode];
        if (group.length == 0) group.start = record->offset;
        group.length += kRecordHeaderSize + record->length;
      }
      if (!read_summary_record(*record)) return false;
    }
  }

  bool read_summary_record(const RecordStart& record) {
    switch (record.opcode) {
      case kSchema:
        return load(record) && parse(record, [&] { deliver_schema(parse_schema(Cursor(content_))); });
      case kChannel:
        return load(record) && parse(record, [&] { deliver_channel(parse_channel(Cursor(content_))); });
      case kStatistics:
        return load(record) && parse(record, [&] { statistics_ = parse_statistics(Cursor(content_)); });
      case kSummaryOffset:
        return load(record) && parse(record, [&] {
                 Cursor content(content_);
                 const auto group = content.u8("group_opcode");
                 const auto start = content.u64("group_start");
                 groups_stated_.push_back({group, {start, content.u64("group_length")}});
               });
      default:  // the indexes: read() scans, it does not seek
        return skip(record);
    }
  }

  bool read_footer(const RecordStart& record) {
    const auto crc_before_content = file_.crc();
    if (record.length != kFooterContentSize)
      return problem(where(record) + ": length " + std::to_string(record.length) + ", a footer has 20");
    if (!load(record)) return false;
    Cursor content(content_);
    const auto stated_start = content.u64("summary_start");
    const auto stated_offset_start = content.u64("summary_offset_start");
    const auto stated_crc = content.u32("summary_crc");
    const auto computed_crc = crc_update(crc_before_content, content_.data(), kFooterContentSize - 4);
    if (stated_crc != 0 && stated_crc != computed_crc)
      return problem("summary at byte " + std::to_string(summary_start_ ? summary_start_ : record.offset) + ": CRC " +
                     hex32(stated_crc) + ", computed " + hex32(computed_crc) + " (content changed)");
    if (stated_start != summary_start_)
      problem(where(record) + ": summary_start " + std::to_string(stated_start) + ", but the summary starts at byte " +
              std::to_string(summary_start_));
    if (stated_offset_start != summary_offset_start_)
      problem(where(record) + ": summary_offset_start " + std::to_string(stated_offset_start) +
              ", but the summary offsets start at byte " + std::to_string(summary_offset_start_));
    for (const auto& [group, stated] : groups_stated_) {
      const auto seen = groups_seen_.find(group);
      if (seen == groups_seen_.end() || seen->second.start != stated.start || seen->second.length != stated.length)
        problem("summary offset for " + record_name(group) + " records: bytes " + std::to_string(stated.start) +
                " + " + std::to_string(stated.length) + " do not hold that group");
    }
    report_.summary_statistics = std::move(statistics_);  // only now known to be intact
    return read_closing_magic();
  }

  bool read_closing_magic() {
    const auto at = std::to_string(file_.offset());
    std::uint8_t magic[sizeof kMagic] = {};
    if (file_.left() < sizeof magic || !file_.read(magic, sizeof magic) ||
        std::memcmp(magic, kMagic, sizeof magic) != 0)
      return problem("byte " + at + ": no closing MCAP magic after the footer");
    if (file_.left() > 0)
      return problem("byte " + std::to_string(file_.offset()) + ": " + std::to_string(file_.left()) +
                     " bytes after the closing magic");
    return true;
  }

  void compare_statistics() {
    if (!report_.summary_statistics) return;
    const auto& stated = *report_.summary_statistics;
    const auto compare = [&](const char* field, std::uint64_t stated_value, std::uint64_t counted) {
      if (stated_value != counted)
        problem("summary statistics: " + std::string(field) + " " + std::to_string(stated_value) +
                ", but the file holds " + std::to_string(counted));
    };
    compare("message_count", stated.message_count, report_.messages);
    compare("schema_count", stated.schema_count, schema_ids_.size());
    compare("channel_count", stated.channel_count, channel_ids_.size());
    compare("attachment_count", stated.attachment_count, attachment_count_);
    compare("metadata_count", stated.metadata_count, metadata_count_);
    compare("chunk_count", stated.chunk_count, report_.chunks);
    compare("message_start_time", stated.message_start_time_ns, start_time_);
    compare("message_end_time", stated.message_end_time_ns, end_time_);
    // An empty map means "not available" (spec), not "no messages".
    if (!stated.channel_message_counts.empty() && stated.channel_message_counts != channel_message_counts_)
      problem("summary statistics: channel_message_counts differ from the messages per channel in the file");
  }

  InputFile file_;
  const ReadCallbacks& callbacks_;
  std::unique_ptr<ZSTD_DCtx, ZstdFree> zstd_;
  ReadReport report_;
  Bytes content_;        // the current record's content
  Bytes chunk_records_;  // the current chunk's uncompressed records
  std::set<std::uint16_t> schema_ids_, channel_ids_;
  std::uint32_t metadata_count_ = 0, attachment_count_ = 0;
  std::uint64_t start_time_ = 0, end_time_ = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts_;
  // The summary as found, to check the footer and the Summary Offset records against.
  std::uint64_t summary_start_ = 0, summary_offset_start_ = 0;
  std::optional<Statistics> statistics_;
  std::map<std::uint8_t, SummaryGroup> groups_seen_;
  std::vector<std::pair<std::uint8_t, SummaryGroup>> groups_stated_;
};

}  // namespace

// ---- Writer ----

struct Writer::Impl {
  Impl(const std::string& path, const WriterOptions& options) : file(path), zstd(ZSTD_createCCtx()) {
    require(zstd != nullptr, path + ": cannot create a zstd compression context");
    const auto level = ZSTD_CCtx_setParameter(zstd.get(), ZSTD_c_compressionLevel, options.zstd_level);
    require(!ZSTD_isError(level), path + ": zstd level " + std::to_string(options.zstd_level) + ": " +
                                      ZSTD_getErrorName(level));
    // Fails where libzstd was built without threads: compression then simply stays in this thread.
    if (options.zstd_workers > 0) (void)ZSTD_CCtx_setParameter(zstd.get(), ZSTD_c_nbWorkers, options.zstd_workers);
  }

  OutputFile file;
  std::unique_ptr<ZSTD_CCtx, ZstdFree> zstd;
  Bytes chunk;  // the open chunk's uncompressed records
  std::uint64_t chunk_start_time = 0, chunk_end_time = 0;
  std::map<std::uint16_t, Bytes> chunk_message_index;  // channel id → its (log_time, offset) entries
  Bytes compressed;
  Bytes scratch;  // records on their way to the file
  // The summary groups, encoded as they grow.
  Bytes schema_records, channel_records, metadata_index_records, chunk_index_records;

  // Writes the record in scratch to the data section and keeps its copy for the summary.
  void write_repeated(Bytes& summary_group) {
    file.write(scratch);
    summary_group.insert(summary_group.end(), scratch.begin(), scratch.end());
    scratch.clear();
  }
};

Writer::Writer(std::string path, WriterOptions options)
    : path_(std::move(path)), options_(std::move(options)), impl_(std::make_unique<Impl>(path_, options_)) {
  impl_->file.write(kMagic, sizeof kMagic);
  auto& out = impl_->scratch;
  const auto start = open_record(out, kHeader);
  put_string(out, options_.profile);
  put_string(out, options_.library);
  close_record(out, start);
  impl_->file.write(out);
  out.clear();
}

Writer::~Writer() {
  if (closed_) return;
  try {
    close();
  } catch (const Error&) {
    // The destructor cannot report; close() is how a caller learns of failures.
  }
}

std::uint64_t Writer::size_bytes() const noexcept { return impl_->file.offset() + impl_->chunk.size(); }

std::uint16_t Writer::add_schema(const std::string& name, const std::string& encoding,
                                 const std::vector<std::uint8_t>& data) {
  require(!closed_, path_ + ": add_schema after close");
  require(statistics_.schema_count < std::numeric_limits<std::uint16_t>::max(), path_ + ": too many schemas");
  const Schema schema{static_cast<std::uint16_t>(statistics_.schema_count + 1), name, encoding, data};
  put_schema_record(impl_->scratch, schema);
  impl_->write_repeated(impl_->schema_records);
  return ++statistics_.schema_count;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, const std::string& topic,
                                  const std::string& message_encoding, const KeyValues& metadata) {
  require(!closed_, path_ + ": add_channel after close");
  require(schema_id <= statistics_.schema_count,
          path_ + ": channel '" + topic + "' refers to schema " + std::to_string(schema_id) + ", which was not added");
  require(statistics_.channel_count < std::numeric_limits<std::uint16_t>::max(), path_ + ": too many channels");
  const Channel channel{static_cast<std::uint16_t>(statistics_.channel_count + 1), schema_id, topic,
                        message_encoding, metadata};
  put_channel_record(impl_->scratch, channel);
  impl_->write_repeated(impl_->channel_records);
  ++statistics_.channel_count;
  return channel.id;
}

void Writer::add_metadata(const Metadata& metadata) {
  require(!closed_, path_ + ": add_metadata after close");
  auto& out = impl_->scratch;
  const auto start = open_record(out, kMetadata);
  put_string(out, metadata.name);
  put_key_values(out, metadata.entries);
  close_record(out, start);
  const auto offset = impl_->file.offset();
  impl_->file.write(out);
  auto& index = impl_->metadata_index_records;
  const auto index_start = open_record(index, kMetadataIndex);
  put_u64(index, offset);
  put_u64(index, out.size());
  put_string(index, metadata.name);
  close_record(index, index_start);
  out.clear();
  ++statistics_.metadata_count;
}

void Writer::write(const MessageView& message) {
  require(!closed_, path_ + ": write after close");
  require(message.channel_id >= 1 && message.channel_id <= statistics_.channel_count,
          path_ + ": message on channel " + std::to_string(message.channel_id) + ", which was not added");
  auto& chunk = impl_->chunk;
  const bool first_in_chunk = chunk.empty();
  auto& index = impl_->chunk_message_index[message.channel_id];
  put_u64(index, message.log_time_ns);
  put_u64(index, chunk.size());
  const auto start = open_record(chunk, kMessage);
  put_u16(chunk, message.channel_id);
  put_u32(chunk, message.sequence);
  put_u64(chunk, message.log_time_ns);
  put_u64(chunk, message.publish_time_ns);
  put_bytes(chunk, message.data, message.size);
  close_record(chunk, start);

  const auto time = message.log_time_ns;
  impl_->chunk_start_time = first_in_chunk ? time : std::min(impl_->chunk_start_time, time);
  impl_->chunk_end_time = first_in_chunk ? time : std::max(impl_->chunk_end_time, time);
  const bool first_in_file = statistics_.message_count == 0;
  statistics_.message_start_time_ns = first_in_file ? time : std::min(statistics_.message_start_time_ns, time);
  statistics_.message_end_time_ns = first_in_file ? time : std::max(statistics_.message_end_time_ns, time);
  ++statistics_.message_count;
  ++statistics_.channel_message_counts[message.channel_id];

  if (chunk.size() >= options_.chunk_size_bytes) flush_chunk();
}

void Writer::flush_chunk() {
  auto& impl = *impl_;
  if (impl.chunk.empty()) return;
  const bool compress = options_.compression == Compression::zstd;
  std::size_t compressed_size = impl.chunk.size();
  if (compress) {
    impl.compressed.resize(ZSTD_compressBound(impl.chunk.size()));
    compressed_size = ZSTD_compress2(impl.zstd.get(), impl.compressed.data(), impl.compressed.size(),
                                     impl.chunk.data(), impl.chunk.size());
    require(!ZSTD_isError(compressed_size), path_ + ": zstd: " + ZSTD_getErrorName(compressed_size));
  }
  const std::string& compression = compress ? kCompression : kNoCompression;
  const std::uint8_t* records = compress ? impl.compressed.data() : impl.chunk.data();

  // The chunk's fields go through scratch, its compressed records straight from their buffer.
  auto& out = impl.scratch;
  out.push_back(kChunk);
  put_u64(out, 8 + 8 + 8 + 4 + 4 + compression.size() + 8 + compressed_size);
  put_u64(out, impl.chunk_start_time);
  put_u64(out, impl.chunk_end_time);
  put_u64(out, impl.chunk.size());
  put_u32(out, crc_update(0, impl.chunk.data(), impl.chunk.size()));
  put_string(out, compression);
  put_u64(out, compressed_size);
  const auto chunk_start = impl.file.offset();
  impl.file.write(out);
  impl.file.write(records, compressed_size);
  const auto chunk_length = impl.file.offset() - chunk_start;
  out.clear();

  // Its Message Index records, by channel id (the map's order), and the Chunk Index that points to them.
  auto& chunk_index = impl.chunk_index_records;
  const auto chunk_index_start = open_record(chunk_index, kChunkIndex);
  put_u64(chunk_index, impl.chunk_start_time);
  put_u64(chunk_index, impl.chunk_end_time);
  put_u64(chunk_index, chunk_start);
  put_u64(chunk_index, chunk_length);
  const auto offsets = open_u32_length(chunk_index);
  for (const auto& [channel, entries] : impl.chunk_message_index) {
    put_u16(chunk_index, channel);
    put_u64(chunk_index, chunk_start + chunk_length + out.size());
    const auto start = open_record(out, kMessageIndex);
    put_u16(out, channel);
    put_u32(out, length_u32(entries.size()));
    put_bytes(out, entries.data(), entries.size());
    close_record(out, start);
  }
  close_u32_length(chunk_index, offsets);
  put_u64(chunk_index, out.size());
  put_string(chunk_index, compression);
  put_u64(chunk_index, compressed_size);
  put_u64(chunk_index, impl.chunk.size());
  close_record(chunk_index, chunk_index_start);
  impl.file.write(out);
  impl.file.flush();
  out.clear();

  ++statistics_.chunk_count;
  impl.chunk.clear();
  impl.chunk_message_index.clear();
}

void Writer::close() {
  if (closed_) return;
  closed_ = true;  // a close() that throws is not retried by the destructor: the file is broken either way
  flush_chunk();
  auto& impl = *impl_;
  auto& out = impl.scratch;
  const auto data_end = open_record(out, kDataEnd);
  put_u32(out, impl.file.crc());
  close_record(out, data_end);
  impl.file.write(out);
  out.clear();

  const auto summary_start = impl.file.offset();
  impl.file.restart_crc();
  Bytes statistics;
  put_statistics_record(statistics, statistics_);
  const std::pair<Opcode, const Bytes*> groups[] = {{kSchema, &impl.schema_records},
                                                    {kChannel, &impl.channel_records},
                                                    {kStatistics, &statistics},
                                                    {kMetadataIndex, &impl.metadata_index_records},
                                                    {kChunkIndex, &impl.chunk_index_records}};
  for (const auto& [opcode, records] : groups) {
    if (records->empty()) continue;
    put_summary_offset_record(out, opcode, impl.file.offset(), records->size());
    impl.file.write(*records);
  }
  const auto summary_offset_start = impl.file.offset();
  impl.file.write(out);
  out.clear();

  // The summary CRC covers the footer up to its own field: written in two steps.
  out.push_back(kFooter);
  put_u64(out, kFooterContentSize);
  put_u64(out, summary_start);
  put_u64(out, summary_offset_start);
  impl.file.write(out);
  out.clear();
  put_u32(out, impl.file.crc());
  impl.file.write(out);
  impl.file.write(kMagic, sizeof kMagic);
  impl.file.close(options_.sync_on_close);
}

// ---- read() and recover() ----

ReadReport read(const std::string& path, const ReadCallbacks& callbacks) {
  return LinearReader(path, callbacks).run();
}

RecoverReport recover(const std::string& input_path, const std::string& output_path, const WriterOptions& options) {
  // The output's Header comes first but read() reports the input's only at the end: peek at it.
  WriterOptions output_options = options;
  {
    const ReadCallbacks none;
    LinearReader peek(input_path, none);
    peek.read_header();
    output_options.profile = peek.report().profile;
    output_options.library = peek.report().library;
  }
  Writer writer(output_path, output_options);
  // The writer numbers schemas and channels 1, 2, ... in the order they come; a file of ours keeps its ids.
  std::map<std::uint16_t, std::uint16_t> schema_ids, channel_ids;
  RecoverReport result;
  ReadCallbacks callbacks;
  callbacks.on_schema = [&](const Schema& schema) {
    schema_ids[schema.id] = writer.add_schema(schema.name, schema.encoding, schema.data);
  };
  callbacks.on_channel = [&](const Channel& channel) {
    const auto schema = schema_ids.find(channel.schema_id);
    const std::uint16_t schema_id = schema == schema_ids.end() ? 0 : schema->second;
    channel_ids[channel.id] = writer.add_channel(schema_id, channel.topic, channel.message_encoding, channel.metadata);
  };
  callbacks.on_metadata = [&](const Metadata& metadata) { writer.add_metadata(metadata); };
  callbacks.on_message = [&](const MessageView& message) {
    const auto channel = channel_ids.find(message.channel_id);
    if (channel == channel_ids.end()) return;  // a message before its channel: nothing can decode it
    MessageView copy = message;
    copy.channel_id = channel->second;
    writer.write(copy);
    ++result.messages;
  };
  auto report = read(input_path, callbacks);
  writer.close();
  result.chunks = report.chunks;
  // A complete input loses nothing: its summary is not carried over but written anew.
  result.bytes_dropped = report.complete ? 0 : report.file_size - report.recoverable_end;
  result.problems = std::move(report.problems);
  return result;
}

}  // namespace deflash::mcap
