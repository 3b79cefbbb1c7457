// MCAP: round trips, the written layout checked byte by byte (with this file's own parser and CRC-32, so that a
// mistake shared by the library's writer and reader still shows), corruption, truncation and recovery.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "deflash/core/error.hpp"
#include "deflash/mcap/mcap.hpp"
#include "scratch_dir.hpp"

namespace deflash::mcap {
namespace {

using Bytes = std::vector<std::uint8_t>;
using deflash::testing::ScratchDir;

const Bytes kMagic = {0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

// ---- Bytes on disk, read without the library ----

Bytes file_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}

void write_file(const std::filesystem::path& path, const Bytes& bytes, std::size_t size) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(size));
}

template <typename T>
T le(const Bytes& bytes, std::uint64_t at) {
  T value = 0;
  for (std::size_t i = 0; i < sizeof(T); ++i) value = static_cast<T>(value | static_cast<T>(T{bytes.at(at + i)} << (8 * i)));
  return value;
}

std::string string_at(const Bytes& bytes, std::uint64_t at) {
  const auto size = le<std::uint32_t>(bytes, at);
  return std::string(bytes.begin() + static_cast<std::ptrdiff_t>(at + 4),
                     bytes.begin() + static_cast<std::ptrdiff_t>(at + 4 + size));
}

// Bitwise CRC-32 (the zlib / IEEE polynomial, reflected): slow, obviously right.
std::uint32_t crc32_of(const Bytes& bytes, std::uint64_t begin, std::uint64_t end) {
  std::uint32_t crc = 0xffffffffu;
  for (auto i = begin; i < end; ++i) {
    crc ^= bytes[i];
    for (int bit = 0; bit < 8; ++bit) crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

struct Record {
  std::uint8_t opcode = 0;
  std::uint64_t offset = 0;  // of the opcode
  std::uint64_t length = 0;  // of the content
  std::uint64_t content() const { return offset + 9; }
  std::uint64_t end() const { return offset + 9 + length; }
};

// The records from `begin` up to and including the first with opcode `last` (or to `end`).
std::vector<Record> records_of(const Bytes& bytes, std::uint64_t begin, std::uint64_t end, std::uint8_t last) {
  std::vector<Record> records;
  for (auto at = begin; at + 9 <= end;) {
    Record record{bytes[at], at, le<std::uint64_t>(bytes, at + 1)};
    records.push_back(record);
    at = record.end();
    if (record.opcode == last) break;
  }
  return records;
}

struct ChunkLayout {
  std::uint64_t offset = 0, end = 0;
  std::uint64_t messages = 0;  // counted from its Message Index records
};

std::vector<ChunkLayout> chunks_of(const Bytes& bytes) {
  std::vector<ChunkLayout> chunks;
  for (const auto& record : records_of(bytes, 8, bytes.size(), 0x0F)) {
    if (record.opcode == 0x06) chunks.push_back({record.offset, record.end(), 0});
    if (record.opcode == 0x07) chunks.back().messages += le<std::uint32_t>(bytes, record.content() + 2) / 16;
  }
  return chunks;
}

// ---- Recordings: what was written, and what read() gives back ----

struct Message {
  std::uint16_t channel = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0, publish_time = 0;
  Bytes data;
  bool operator==(const Message& other) const {
    return channel == other.channel && sequence == other.sequence && log_time == other.log_time &&
           publish_time == other.publish_time && data == other.data;
  }
};

struct Contents {
  std::vector<Schema> schemas;
  std::vector<Channel> channels;
  std::vector<Metadata> metadata;
  std::vector<Message> messages;
};

void write_message(Writer& writer, const Message& message) {
  writer.write({message.channel, message.sequence, message.log_time, message.publish_time, message.data.data(),
                message.data.size()});
}

ReadReport read_all(const std::filesystem::path& path, Contents& contents) {
  ReadCallbacks callbacks;
  callbacks.on_schema = [&](const Schema& schema) { contents.schemas.push_back(schema); };
  callbacks.on_channel = [&](const Channel& channel) { contents.channels.push_back(channel); };
  callbacks.on_metadata = [&](const Metadata& metadata) { contents.metadata.push_back(metadata); };
  callbacks.on_message = [&](const MessageView& view) {
    contents.messages.push_back({view.channel_id, view.sequence, view.log_time_ns, view.publish_time_ns,
                                 Bytes(view.data, view.data + view.size)});
  };
  return read(path.string(), callbacks);
}

void expect_same(const Schema& a, const Schema& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.name, b.name);
  EXPECT_EQ(a.encoding, b.encoding);
  EXPECT_EQ(a.data, b.data);
}
void expect_same(const Channel& a, const Channel& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.schema_id, b.schema_id);
  EXPECT_EQ(a.topic, b.topic);
  EXPECT_EQ(a.message_encoding, b.message_encoding);
  EXPECT_EQ(a.metadata, b.metadata);
}
void expect_same(const Statistics& a, const Statistics& b) {
  EXPECT_EQ(a.message_count, b.message_count);
  EXPECT_EQ(a.schema_count, b.schema_count);
  EXPECT_EQ(a.channel_count, b.channel_count);
  EXPECT_EQ(a.attachment_count, b.attachment_count);
  EXPECT_EQ(a.metadata_count, b.metadata_count);
  EXPECT_EQ(a.chunk_count, b.chunk_count);
  EXPECT_EQ(a.message_start_time_ns, b.message_start_time_ns);
  EXPECT_EQ(a.message_end_time_ns, b.message_end_time_ns);
  EXPECT_EQ(a.channel_message_counts, b.channel_message_counts);
}

// Messages [begin, end) of `all` must be exactly `got`, in order (one failure message, not thousands).
::testing::AssertionResult same_messages(const std::vector<Message>& got, const std::vector<Message>& all,
                                         std::size_t count) {
  if (got.size() != count) return ::testing::AssertionFailure() << got.size() << " messages, expected " << count;
  for (std::size_t i = 0; i < count; ++i)
    if (!(got[i] == all[i])) return ::testing::AssertionFailure() << "message " << i << " differs";
  return ::testing::AssertionSuccess();
}

// Random messages: mostly small, some up to 200 kB, random or compressible bytes, times mostly increasing.
class MessageSource {
 public:
  explicit MessageSource(std::uint64_t seed) : random_(seed) {}
  Message next(std::uint16_t channel, std::size_t max_size) {
    Message message;
    message.channel = channel;
    message.sequence = sequence_++;
    time_ += random_() % 1000000;
    message.log_time = time_ - random_() % 3000;  // a little out of order now and then
    message.publish_time = message.log_time - random_() % 500;
    const auto size = random_() % 100 == 0 ? random_() % (max_size + 1) : random_() % std::min<std::size_t>(2001, max_size + 1);
    message.data.resize(size);
    const bool compressible = random_() % 2 == 0;
    for (std::size_t i = 0; i < size; ++i)
      message.data[i] = compressible ? static_cast<std::uint8_t>("deflash "[i % 8]) : static_cast<std::uint8_t>(random_());
    return message;
  }

 private:
  std::mt19937_64 random_;
  std::uint32_t sequence_ = 0;
  std::uint64_t time_ = 1'700'000'000'000'000'000ull;
};

// A recording whose contents are known: schemas, channels (one without schema), metadata and `count` messages;
// a channel and a metadata record are added midway, and flush_chunk() is called every `batch` messages.
Contents write_recording(const std::filesystem::path& path, WriterOptions options, std::size_t count,
                         std::size_t batch = 0, std::size_t max_size = 200'000) {
  Contents written;
  Writer writer(path.string(), options);
  const auto add_schema = [&](const std::string& name, const std::string& text) {
    const Bytes data(text.begin(), text.end());
    written.schemas.push_back({writer.add_schema(name, "omgidl", data), name, "omgidl", data});
  };
  const auto add_channel = [&](std::uint16_t schema, const std::string& topic, const KeyValues& metadata) {
    written.channels.push_back({writer.add_channel(schema, topic, "cdr", metadata), schema, topic, "cdr", metadata});
  };
  add_schema("deflash::bus::JobStatus", "module deflash { struct JobStatus { string id; }; };");
  add_schema("deflash::bus::Cloud", "module deflash { struct Cloud { sequence<octet> points; }; };");
  add_schema("empty", "");
  add_channel(1, "deflash_job_status", {{"qos", "reliable"}, {"offered_qos_profiles", "- history: keep_last"}});
  add_channel(2, "deflash_cloud", {});
  add_channel(0, "deflash_raw", {{"note", "no schema"}});
  written.metadata.push_back({"cell", {{"robot_id", "r1"}, {"git_sha", "00c3c75"}}});
  writer.add_metadata(written.metadata.back());

  MessageSource source(1);
  for (std::size_t i = 0; i < count; ++i) {
    if (i == count / 2) {
      add_channel(1, "deflash_job_status_late", {{"joined", "midway"}});
      written.metadata.push_back({"midway", {}});
      writer.add_metadata(written.metadata.back());
    }
    const auto channel = static_cast<std::uint16_t>(1 + i % written.channels.size());
    written.messages.push_back(source.next(channel, max_size));
    write_message(writer, written.messages.back());
    if (batch != 0 && (i + 1) % batch == 0) writer.flush_chunk();
  }
  writer.close();
  return written;
}

void expect_contents(const Contents& got, const Contents& written, std::size_t message_count) {
  ASSERT_EQ(got.schemas.size(), written.schemas.size());
  for (std::size_t i = 0; i < got.schemas.size(); ++i) expect_same(got.schemas[i], written.schemas[i]);
  ASSERT_EQ(got.channels.size(), written.channels.size());
  for (std::size_t i = 0; i < got.channels.size(); ++i) expect_same(got.channels[i], written.channels[i]);
  ASSERT_EQ(got.metadata.size(), written.metadata.size());
  for (std::size_t i = 0; i < got.metadata.size(); ++i) {
    EXPECT_EQ(got.metadata[i].name, written.metadata[i].name);
    EXPECT_EQ(got.metadata[i].entries, written.metadata[i].entries);
  }
  EXPECT_TRUE(same_messages(got.messages, written.messages, message_count));
}

WriterOptions small_chunks(std::size_t chunk_size) {
  WriterOptions options;
  options.chunk_size_bytes = chunk_size;
  options.sync_on_close = false;
  return options;
}

std::string flip_byte(const std::filesystem::path& path, std::uint64_t at) {
  auto bytes = file_bytes(path);
  bytes.at(at) ^= 0x5a;
  write_file(path, bytes, bytes.size());
  return path.string();
}

// ---- Tests ----

TEST(Mcap, RoundTripsEveryRecordByteExact) {
  ScratchDir scratch;
  const auto path = scratch.file("round_trip.mcap");
  WriterOptions options = small_chunks(1u << 20);
  options.profile = "x-deflash";
  options.library = "deflash-test";
  const auto written = write_recording(path, options, 10'000);
  const auto& sent = written.messages;  // the sizes span 0 B .. 200 kB
  EXPECT_TRUE(std::any_of(sent.begin(), sent.end(), [](const Message& m) { return m.data.empty(); }));
  EXPECT_TRUE(std::any_of(sent.begin(), sent.end(), [](const Message& m) { return m.data.size() > 150'000; }));

  Contents got;
  const auto report = read_all(path, got);
  EXPECT_TRUE(report.complete);
  EXPECT_TRUE(report.problems.empty()) << report.problems.front();
  EXPECT_EQ(report.profile, "x-deflash");
  EXPECT_EQ(report.library, "deflash-test");
  EXPECT_EQ(report.file_size, std::filesystem::file_size(path));
  EXPECT_EQ(report.messages, 10'000u);
  EXPECT_GT(report.chunks, 5u);
  expect_contents(got, written, written.messages.size());

  ASSERT_TRUE(report.summary_statistics.has_value());
  Statistics expected;
  expected.message_count = 10'000;
  expected.schema_count = 3;
  expected.channel_count = 4;
  expected.metadata_count = 2;
  expected.chunk_count = static_cast<std::uint32_t>(report.chunks);
  expected.message_start_time_ns = expected.message_end_time_ns = written.messages.front().log_time;
  for (const auto& message : written.messages) {
    expected.message_start_time_ns = std::min(expected.message_start_time_ns, message.log_time);
    expected.message_end_time_ns = std::max(expected.message_end_time_ns, message.log_time);
    ++expected.channel_message_counts[message.channel];
  }
  expect_same(*report.summary_statistics, expected);
}

TEST(Mcap, UncompressedChunksRoundTripAndAreStoredAsTheyAre) {
  ScratchDir scratch;
  const auto path = scratch.file("uncompressed.mcap");
  WriterOptions options = small_chunks(256 * 1024);
  options.compression = Compression::none;
  const auto written = write_recording(path, options, 2'000);
  std::uint64_t payload = 0;
  for (const auto& message : written.messages) payload += message.data.size();
  // Stored: the file is at least as large as the payload (compressible messages included).
  EXPECT_GE(std::filesystem::file_size(path), payload);
  Contents got;
  const auto report = read_all(path, got);
  EXPECT_TRUE(report.complete);
  EXPECT_TRUE(report.problems.empty()) << report.problems.front();
  EXPECT_GT(report.chunks, 3u);
  expect_contents(got, written, written.messages.size());
}

TEST(Mcap, EmptyFileIsComplete) {
  ScratchDir scratch;
  const auto path = scratch.file("empty.mcap").string();
  {
    Writer writer(path, small_chunks(1024));
    writer.flush_chunk();  // nothing open: writes nothing
    EXPECT_EQ(writer.statistics().chunk_count, 0u);
  }  // the destructor closes
  Contents got;
  const auto report = read_all(path, got);
  EXPECT_TRUE(report.complete);
  EXPECT_EQ(report.messages, 0u);
  ASSERT_TRUE(report.summary_statistics.has_value());
  EXPECT_EQ(report.summary_statistics->message_count, 0u);
  EXPECT_EQ(report.summary_statistics->message_start_time_ns, 0u);
}

TEST(Mcap, SizeBytesCountsTheOpenChunk) {
  ScratchDir scratch;
  Writer writer(scratch.file("size.mcap").string(), small_chunks(1u << 20));
  const auto channel = writer.add_channel(0, "t", "cdr", {});
  const auto before = writer.size_bytes();
  const Bytes data(1000, 7);
  writer.write({channel, 0, 1, 1, data.data(), data.size()});
  EXPECT_EQ(writer.size_bytes(), before + 9 + 22 + 1000);  // one uncompressed Message record
  writer.close();
  EXPECT_TRUE(writer.closed());
  EXPECT_EQ(writer.size_bytes(), std::filesystem::file_size(writer.path()));
}

// The layout, parsed here at the byte level: magic at both ends, the data section's records in the documented
// order, Data End's CRC, the footer's offsets and CRC, the summary groups and the indexes pointing at real records.
TEST(Mcap, LayoutMatchesTheSpecification) {
  ScratchDir scratch;
  const auto path = scratch.file("layout.mcap");
  WriterOptions options = small_chunks(16 * 1024);
  options.profile = "ros2";
  const auto written = write_recording(path, options, 300, 0, 4000);
  const auto bytes = file_bytes(path);
  const auto size = bytes.size();

  ASSERT_GT(size, 16u);
  EXPECT_EQ(Bytes(bytes.begin(), bytes.begin() + 8), kMagic);
  EXPECT_EQ(Bytes(bytes.end() - 8, bytes.end()), kMagic);

  // Data section.
  const auto data = records_of(bytes, 8, size, 0x0F);
  ASSERT_GE(data.size(), 4u);
  EXPECT_EQ(data.front().opcode, 0x01);
  EXPECT_EQ(string_at(bytes, data.front().content()), "ros2");
  EXPECT_EQ(string_at(bytes, data.front().content() + 4 + 4), "deflash");
  const auto& data_end = data.back();
  ASSERT_EQ(data_end.opcode, 0x0F);
  ASSERT_EQ(data_end.length, 4u);
  EXPECT_EQ(le<std::uint32_t>(bytes, data_end.content()), crc32_of(bytes, 0, data_end.offset));
  EXPECT_EQ(data[1].opcode, 0x03);  // the schemas and channels come before any chunk
  std::vector<std::uint64_t> chunk_offsets;
  for (std::size_t i = 1; i + 1 < data.size(); ++i) {
    const auto& record = data[i];
    ASSERT_TRUE((record.opcode >= 0x03 && record.opcode <= 0x07 && record.opcode != 0x05) || record.opcode == 0x0C)
        << "opcode " << int(record.opcode) << " at " << record.offset;
    if (record.opcode != 0x06) continue;
    chunk_offsets.push_back(record.offset);
    EXPECT_EQ(string_at(bytes, record.content() + 28), "zstd");
    EXPECT_EQ(le<std::uint64_t>(bytes, record.content() + 36), record.length - 44);  // compressed records
    // Its Message Index records follow, one per channel, by channel id.
    ASSERT_EQ(data[i + 1].opcode, 0x07);
    for (auto j = i + 2; data[j].opcode == 0x07; ++j)
      EXPECT_LT(le<std::uint16_t>(bytes, data[j - 1].content()), le<std::uint16_t>(bytes, data[j].content()));
  }
  EXPECT_GT(chunk_offsets.size(), 3u);

  // Footer.
  const auto footer = size - 8 - 9 - 20;
  ASSERT_EQ(bytes[footer], 0x02);
  ASSERT_EQ(le<std::uint64_t>(bytes, footer + 1), 20u);
  const auto summary_start = le<std::uint64_t>(bytes, footer + 9);
  const auto summary_offset_start = le<std::uint64_t>(bytes, footer + 17);
  EXPECT_EQ(summary_start, data_end.end());
  EXPECT_EQ(bytes.at(summary_start), 0x03);
  EXPECT_EQ(bytes.at(summary_offset_start), 0x0E);
  EXPECT_EQ(le<std::uint32_t>(bytes, footer + 25), crc32_of(bytes, summary_start, footer + 9 + 16));

  // Summary: groups by opcode in the documented order, each pointed to by its Summary Offset.
  const auto summary = records_of(bytes, summary_start, summary_offset_start, 0);
  std::vector<std::uint8_t> group_order;
  for (const auto& record : summary)
    if (group_order.empty() || group_order.back() != record.opcode) group_order.push_back(record.opcode);
  EXPECT_EQ(group_order, (std::vector<std::uint8_t>{0x03, 0x04, 0x0B, 0x0D, 0x08}));
  const auto offsets = records_of(bytes, summary_offset_start, footer, 0);
  ASSERT_EQ(offsets.size(), group_order.size());
  for (const auto& offset : offsets) {
    ASSERT_EQ(offset.opcode, 0x0E);
    const auto group = bytes[offset.content()];
    const auto start = le<std::uint64_t>(bytes, offset.content() + 1);
    const auto length = le<std::uint64_t>(bytes, offset.content() + 9);
    for (const auto& record : records_of(bytes, start, start + length, 0)) EXPECT_EQ(record.opcode, group);
    EXPECT_EQ(records_of(bytes, start, start + length, 0).back().end(), start + length);
  }

  std::vector<std::uint64_t> indexed_chunks;
  for (const auto& record : summary) {
    if (record.opcode == 0x0B) {
      EXPECT_EQ(le<std::uint64_t>(bytes, record.content()), written.messages.size());
      EXPECT_EQ(le<std::uint32_t>(bytes, record.content() + 22), chunk_offsets.size());
    }
    if (record.opcode == 0x0D) {
      EXPECT_EQ(bytes.at(le<std::uint64_t>(bytes, record.content())), 0x0C);
    }
    if (record.opcode != 0x08) continue;
    const auto chunk = le<std::uint64_t>(bytes, record.content() + 16);
    indexed_chunks.push_back(chunk);
    EXPECT_EQ(9 + le<std::uint64_t>(bytes, chunk + 1), le<std::uint64_t>(bytes, record.content() + 24));
    const auto map_size = le<std::uint32_t>(bytes, record.content() + 32);
    for (std::uint32_t entry = 0; entry < map_size; entry += 10) {
      const auto channel = le<std::uint16_t>(bytes, record.content() + 36 + entry);
      const auto index = le<std::uint64_t>(bytes, record.content() + 38 + entry);
      EXPECT_EQ(bytes.at(index), 0x07);
      EXPECT_EQ(le<std::uint16_t>(bytes, index + 9), channel);
    }
  }
  EXPECT_EQ(indexed_chunks, chunk_offsets);
}

TEST(Mcap, CorruptChunkStopsTheReadThere) {
  ScratchDir scratch;
  const auto path = scratch.file("corrupt_chunk.mcap");
  const auto written = write_recording(path, small_chunks(64 * 1024), 600, 0, 4000);
  const auto chunks = chunks_of(file_bytes(path));
  ASSERT_GE(chunks.size(), 4u);
  const auto& bad = chunks[2];
  flip_byte(path, bad.offset + 9 + 44 + (bad.end - bad.offset - 9 - 44) / 2);  // inside the compressed records

  Contents got;
  const auto report = read_all(path, got);
  EXPECT_FALSE(report.complete);
  ASSERT_EQ(report.problems.size(), 1u);
  EXPECT_NE(report.problems[0].find("chunk at byte " + std::to_string(bad.offset)), std::string::npos)
      << report.problems[0];
  EXPECT_EQ(report.chunks, 2u);
  EXPECT_EQ(report.recoverable_end, bad.offset);
  EXPECT_TRUE(same_messages(got.messages, written.messages, chunks[0].messages + chunks[1].messages));
}

TEST(Mcap, ChangedMessageIndexFailsTheDataSectionCrc) {
  ScratchDir scratch;
  const auto path = scratch.file("corrupt_index.mcap");
  const auto written = write_recording(path, small_chunks(64 * 1024), 300, 0, 4000);
  const auto chunks = chunks_of(file_bytes(path));
  flip_byte(path, chunks[0].end + 9 + 2 + 4);  // a log_time byte of the first Message Index: not in any chunk CRC

  Contents got;
  const auto report = read_all(path, got);
  EXPECT_FALSE(report.complete);
  ASSERT_EQ(report.problems.size(), 1u);
  EXPECT_NE(report.problems[0].find("data section CRC"), std::string::npos) << report.problems[0];
  EXPECT_EQ(got.messages.size(), written.messages.size());
}

TEST(Mcap, ChangedSummaryFailsTheSummaryCrc) {
  ScratchDir scratch;
  const auto path = scratch.file("corrupt_summary.mcap");
  const auto written = write_recording(path, small_chunks(64 * 1024), 300, 0, 4000);
  const auto bytes = file_bytes(path);
  const auto summary_start = le<std::uint64_t>(bytes, bytes.size() - 8 - 20);
  const Record schema{bytes.at(summary_start), summary_start, le<std::uint64_t>(bytes, summary_start + 1)};
  ASSERT_EQ(schema.opcode, 0x03);
  flip_byte(path, schema.end() - 1);  // the last byte of the first schema's text: the framing stays intact

  Contents got;
  const auto report = read_all(path, got);
  EXPECT_FALSE(report.complete);
  ASSERT_EQ(report.problems.size(), 1u);
  EXPECT_NE(report.problems[0].find("summary at byte " + std::to_string(summary_start) + ": CRC"), std::string::npos)
      << report.problems[0];
  EXPECT_FALSE(report.summary_statistics.has_value());
  EXPECT_EQ(got.messages.size(), written.messages.size());
  EXPECT_EQ(got.schemas.size(), written.schemas.size());  // the summary's copies are not delivered again
}

TEST(Mcap, TruncatedFilesNeverCrashAndDeliverTheWholeChunks) {
  ScratchDir scratch;
  const auto path = scratch.file("whole.mcap");
  const auto written = write_recording(path, small_chunks(16 * 1024), 800, 0, 3000);
  const auto bytes = file_bytes(path);
  const auto chunks = chunks_of(bytes);
  ASSERT_GT(chunks.size(), 10u);

  std::mt19937_64 random(42);
  std::vector<std::uint64_t> cuts = {0, 7, 8, 9, 20, bytes.size() - 1, bytes.size() - 8, bytes.size() - 9};
  while (cuts.size() < 200) cuts.push_back(random() % bytes.size());
  const auto cut_path = scratch.file("cut.mcap");
  for (const auto cut : cuts) {
    write_file(cut_path, bytes, cut);
    if (cut < 8) {
      EXPECT_THROW(read(cut_path.string(), {}), Error) << "cut at " << cut;
      continue;
    }
    Contents got;
    ReadReport report;
    ASSERT_NO_THROW(report = read_all(cut_path, got)) << "cut at " << cut;
    EXPECT_FALSE(report.complete) << "cut at " << cut;
    EXPECT_FALSE(report.problems.empty()) << "cut at " << cut;
    EXPECT_LE(report.recoverable_end, cut);
    std::uint64_t whole = 0, whole_end = 8;
    for (const auto& chunk : chunks)
      if (chunk.end <= cut) whole += chunk.messages, whole_end = chunk.end;
    EXPECT_GE(report.recoverable_end, whole_end) << "cut at " << cut;
    EXPECT_TRUE(same_messages(got.messages, written.messages, whole)) << "cut at " << cut;
  }
}

void expect_recovers(const std::filesystem::path& input, const Contents& written, std::size_t messages,
                     std::size_t channels, std::size_t chunks) {
  const auto output = input.string() + ".recovered";
  const auto recovered = recover(input.string(), output, small_chunks(64 * 1024));
  EXPECT_EQ(recovered.chunks, chunks);
  EXPECT_EQ(recovered.messages, messages);
  Contents got;
  const auto report = read_all(output, got);
  EXPECT_TRUE(report.complete) << (report.problems.empty() ? "" : report.problems.front());
  EXPECT_EQ(report.profile, "x-audit");
  EXPECT_EQ(report.library, "deflash-recorder");
  Contents expected = written;
  expected.channels.resize(channels);
  expected.metadata.resize(channels > 3 ? 2 : 1);  // the second metadata record comes with the late channel
  expect_contents(got, expected, messages);
}

TEST(Mcap, RecoverKeepsTheChunksBeforeTheCut) {
  ScratchDir scratch;
  const auto path = scratch.file("killed.mcap");
  WriterOptions options = small_chunks(1u << 30);  // only flush_chunk() closes chunks
  options.profile = "x-audit";
  options.library = "deflash-recorder";
  const auto written = write_recording(path, options, 1000, 100, 20'000);
  const auto bytes = file_bytes(path);
  const auto chunks = chunks_of(bytes);
  ASSERT_EQ(chunks.size(), 10u);

  for (const std::size_t k : {0u, 1u, 4u, 5u, 9u}) {
    SCOPED_TRACE("cut in chunk " + std::to_string(k));
    const auto cut = chunks[k].offset + (chunks[k].end - chunks[k].offset) / 2;
    const auto input = scratch.file("cut_" + std::to_string(k) + ".mcap");
    write_file(input, bytes, cut);
    // The late channel and metadata record come after the 500th message, i.e. just before chunk 5.
    expect_recovers(input, written, 100 * k, k >= 5 ? 4 : 3, k);
    const auto recovered = recover(input.string(), scratch.file("again.mcap").string(), {});
    EXPECT_EQ(recovered.bytes_dropped, cut - chunks[k].offset);
    EXPECT_FALSE(recovered.problems.empty());
  }
  // A complete file recovers whole, with nothing to report.
  const auto whole = recover(path.string(), scratch.file("whole_again.mcap").string(), {});
  EXPECT_TRUE(whole.problems.empty());
  EXPECT_EQ(whole.bytes_dropped, 0u);
  EXPECT_EQ(whole.messages, 1000u);
}

// A recorder killed with a chunk open: a forked child writes three flushed chunks and a partial fourth, then
// _exit()s without close() or destructors, so its buffers are never written.
TEST(Mcap, RecoverAFileWhoseWriterNeverClosed) {
  ScratchDir scratch;
  const auto killed = scratch.file("killed.mcap");
  MessageSource source(7);
  std::vector<Message> messages;
  for (int i = 0; i < 350; ++i) messages.push_back(source.next(static_cast<std::uint16_t>(1 + i % 3), 30'000));
  std::fflush(nullptr);  // nothing of ours buffered twice
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    try {
      WriterOptions options = small_chunks(1u << 30);
      options.profile = "x-audit";
      Writer writer(killed.string(), options);
      writer.add_schema("s", "omgidl", {});
      for (int channel = 0; channel < 3; ++channel) writer.add_channel(1, "t" + std::to_string(channel), "cdr", {});
      for (std::size_t i = 0; i < messages.size(); ++i) {
        write_message(writer, messages[i]);
        if ((i + 1) % 100 == 0) writer.flush_chunk();
      }
      _exit(0);  // with the writer in scope: no destructor, no close()
    } catch (...) {
      _exit(2);
    }
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0);

  const auto output = scratch.file("recovered.mcap");
  const auto recovered = recover(killed.string(), output.string(), small_chunks(1u << 20));
  EXPECT_EQ(recovered.chunks, 3u);
  EXPECT_EQ(recovered.messages, 300u);
  EXPECT_EQ(recovered.bytes_dropped, 0u);  // flush_chunk() left whole records behind it
  Contents got;
  const auto report = read_all(output, got);
  EXPECT_TRUE(report.complete);
  EXPECT_EQ(report.profile, "x-audit");
  EXPECT_EQ(got.channels.size(), 3u);
  EXPECT_TRUE(same_messages(got.messages, messages, 300));
}

void expect_error_naming(const std::function<void()>& action, const std::string& path, const std::string& what) {
  try {
    action();
    ADD_FAILURE() << "no error for " << path;
  } catch (const Error& error) {
    const std::string message = error.what();
    EXPECT_NE(message.find(path), std::string::npos) << message;
    EXPECT_NE(message.find(what), std::string::npos) << message;
  }
}

TEST(Mcap, ErrorsNameTheFileAndWhatFailed) {
  ScratchDir scratch;
  const auto text = scratch.file("notes.txt").string();
  std::ofstream(text) << "not a recording, but long enough to hold a magic\n";
  expect_error_naming([&] { read(text, {}); }, text, "not an MCAP file");
  expect_error_naming([&] { recover(text, scratch.file("out.mcap").string(), {}); }, text, "not an MCAP file");
  EXPECT_FALSE(std::filesystem::exists(scratch.file("out.mcap")));
  const auto missing = scratch.file("missing.mcap").string();
  expect_error_naming([&] { read(missing, {}); }, missing, "No such file or directory");

  const auto no_directory = scratch.file("no_such_dir/out.mcap").string();
  expect_error_naming([&] { Writer writer(no_directory, {}); }, no_directory, "cannot create");
  const auto under_a_file = text + "/out.mcap";  // a parent that is a file: unwritable even for root
  expect_error_naming([&] { Writer writer(under_a_file, {}); }, under_a_file, "cannot create");

  const auto good = scratch.file("good.mcap");
  write_recording(good, small_chunks(1u << 20), 10);
  expect_error_naming([&] { recover(good.string(), no_directory, {}); }, no_directory, "cannot create");

  Writer writer(scratch.file("misuse.mcap").string(), small_chunks(1024));
  const auto path = writer.path();
  expect_error_naming([&] { writer.add_channel(3, "t", "cdr", {}); }, path, "schema 3");
  expect_error_naming([&] { writer.write({1, 0, 0, 0, nullptr, 0}); }, path, "channel 1");
  writer.close();
  expect_error_naming([&] { writer.add_schema("s", "", {}); }, path, "after close");

  if (std::filesystem::exists("/dev/full")) {
    Writer full("/dev/full", {});
    const auto channel = full.add_channel(0, "t", "cdr", {});
    const Bytes data(100'000, 1);
    full.write({channel, 0, 0, 0, data.data(), data.size()});
    expect_error_naming([&] { full.close(); }, "/dev/full", "cannot write: No space left on device");
  }
}

}  // namespace
}  // namespace deflash::mcap
