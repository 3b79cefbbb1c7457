#include "deflash/audit/chain.hpp"

#include <fcntl.h>
#include <openssl/evp.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string_view>

#include "deflash/core/error.hpp"
#include "deflash/io/file.hpp"

namespace deflash::audit {
namespace fs = std::filesystem;

namespace {

bool all_digits(std::string_view text) {
  return !text.empty() && std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}

// The index of a closed file's name, deflash-<index, 6+ digits>-<yyyymmdd>T<hhmmss>Z.mcap; none for others.
std::optional<std::uint64_t> index_in_name(const fs::path& file) {
  const std::string name = file.filename().string();
  constexpr std::string_view prefix = "deflash-", suffix = "Z.mcap";
  constexpr std::size_t stamp_size = 8 + 1 + 6;  // yyyymmddThhmmss
  if (name.size() < prefix.size() + 6 + 1 + stamp_size + suffix.size() || name.compare(0, prefix.size(), prefix) != 0 ||
      name.compare(name.size() - suffix.size(), suffix.size(), suffix) != 0) {
    return std::nullopt;
  }
  const std::string_view middle =
      std::string_view(name).substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  const std::size_t dash = middle.size() - stamp_size - 1;
  const std::string_view index = middle.substr(0, dash), stamp = middle.substr(dash + 1);
  if (middle[dash] != '-' || index.size() < 6 || index.size() > 19 || !all_digits(index) ||
      !all_digits(stamp.substr(0, 8)) || stamp[8] != 'T' || !all_digits(stamp.substr(9))) {
    return std::nullopt;
  }
  return std::stoull(std::string(index));
}

std::string utc_stamp(std::time_t t, const char* format) {
  std::tm utc{};
  gmtime_r(&t, &utc);
  char text[32];
  std::strftime(text, sizeof text, format, &utc);
  return text;
}

fs::path sidecar_of(const fs::path& file) { return fs::path(file.string() + ".sha256"); }

// The digest a .sha256 file records, and the file name it records it for.
struct Sidecar {
  std::string sha256;
  std::string name;
};

std::optional<Sidecar> read_sidecar(const fs::path& file) {
  std::ifstream in(sidecar_of(file));
  if (!in) return std::nullopt;
  Sidecar sidecar;
  in >> sidecar.sha256 >> sidecar.name;
  if (sidecar.sha256.size() != 64) return std::nullopt;
  return sidecar;
}

void write_sidecar(const fs::path& file, const std::string& sha256) {
  io::write_file_atomically(sidecar_of(file), sha256 + "  " + file.filename().string() + "\n");
}

void sync_directory(const fs::path& directory) {
  const int fd = ::open(directory.c_str(), O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  (void)::fsync(fd);
  ::close(fd);
}

void rename_durably(const fs::path& from, const fs::path& to) {
  std::error_code error;
  fs::rename(from, to, error);
  require(!error, "cannot rename " + from.string() + " to " + to.filename().string() + ": " + error.message());
  sync_directory(to.parent_path());
}

// The chain record of a file, as read from its first Metadata record of that name.
struct ChainRecord {
  std::uint64_t index = 0;
  std::string previous_file;
  std::string previous_sha256;
};

std::optional<ChainRecord> chain_record_of(const mcap::Metadata& metadata) {
  if (metadata.name != kChainRecord) return std::nullopt;
  ChainRecord record;
  const auto value = [&](const char* key) {
    const auto it = metadata.entries.find(key);
    return it == metadata.entries.end() ? std::string() : it->second;
  };
  try {
    record.index = std::stoull(value("index"));
  } catch (const std::exception&) {
    return std::nullopt;
  }
  record.previous_file = value("previous_file");
  record.previous_sha256 = value("previous_sha256");
  return record;
}

}  // namespace

std::string sha256_of_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  require(static_cast<bool>(in), "cannot read " + path.string() + " to take its SHA-256");
  std::unique_ptr<EVP_MD_CTX, decltype(&EVP_MD_CTX_free)> context(EVP_MD_CTX_new(), &EVP_MD_CTX_free);
  require(context && EVP_DigestInit_ex(context.get(), EVP_sha256(), nullptr) == 1, "cannot start a SHA-256");
  std::vector<char> buffer(1 << 20);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    if (in.gcount() > 0) EVP_DigestUpdate(context.get(), buffer.data(), static_cast<std::size_t>(in.gcount()));
  }
  require(in.eof(), "error reading " + path.string() + " to take its SHA-256");
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int length = 0;
  EVP_DigestFinal_ex(context.get(), digest.data(), &length);
  std::string hex;
  char byte[3];
  for (unsigned int i = 0; i < length; ++i) {
    std::snprintf(byte, sizeof byte, "%02x", digest[i]);
    hex += byte;
  }
  return hex;
}

std::vector<fs::path> chain_files(const fs::path& directory) {
  std::vector<fs::path> files;
  std::error_code error;
  for (const fs::directory_entry& entry : fs::directory_iterator(directory, error)) {
    if (entry.is_regular_file() && index_in_name(entry.path())) files.push_back(entry.path());
  }
  require(!error, "cannot list " + directory.string() + ": " + error.message());
  // By index, not by name: deflash-1000000-… sorts before deflash-999999-… as text.
  std::sort(files.begin(), files.end(), [](const fs::path& a, const fs::path& b) {
    return std::make_pair(*index_in_name(a), a.filename()) < std::make_pair(*index_in_name(b), b.filename());
  });
  return files;
}

std::vector<fs::path> recording_files(const std::vector<fs::path>& paths) {
  std::vector<fs::path> files;
  for (const fs::path& path : paths) {
    if (fs::is_directory(path)) {
      const std::vector<fs::path> chain = chain_files(path);
      require(!chain.empty(), "no recording files in " + path.string());
      files.insert(files.end(), chain.begin(), chain.end());
    } else {
      require(fs::is_regular_file(path), path.string() + ": no such recording file or directory");
      files.push_back(path);
    }
  }
  return files;
}

std::vector<std::string> read_recording(const std::vector<fs::path>& files, const MessageCallback& on_message) {
  std::vector<std::string> problems;
  for (const fs::path& file : files) {
    std::map<std::uint16_t, std::string> topics;
    mcap::ReadCallbacks callbacks;
    callbacks.on_channel = [&](const mcap::Channel& channel) { topics[channel.id] = channel.topic; };
    callbacks.on_message = [&](const mcap::MessageView& message) {
      const auto topic = topics.find(message.channel_id);
      on_message(topic == topics.end() ? std::string() : topic->second, message);
    };
    const mcap::ReadReport report = mcap::read(file.string(), callbacks);
    for (const std::string& problem : report.problems) problems.push_back(file.filename().string() + ": " + problem);
  }
  return problems;
}

DirectoryLock::DirectoryLock(const fs::path& directory) {
  const fs::path lock = directory / ".lock";
  fd_ = ::open(lock.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
  require(fd_ >= 0, "cannot open " + lock.string());
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    ::close(fd_);
    throw Error("a recorder is writing " + directory.string() + " (it holds " + lock.string() + "); stop it first");
  }
}

DirectoryLock::~DirectoryLock() { ::close(fd_); }

RecoveredFile complete_active_file(const fs::path& active_file, const mcap::WriterOptions& options) {
  RecoveredFile result;
  std::string final_name = active_file.string();
  require(final_name.size() > 7 && final_name.compare(final_name.size() - 7, 7, ".active") == 0,
          active_file.string() + " is not a .active recording file");
  final_name.resize(final_name.size() - 7);
  result.file = final_name;

  bool has_chain_record = false;
  mcap::ReadCallbacks callbacks;
  callbacks.on_metadata = [&](const mcap::Metadata& metadata) { has_chain_record |= metadata.name == kChainRecord; };
  mcap::ReadReport read;
  try {
    read = mcap::read(active_file.string(), callbacks);
  } catch (const Error&) {
    read = {};  // cut before the end of the MCAP magic: nothing was recorded in it
  }
  if (!has_chain_record && read.messages == 0) {
    // Killed before its chain record reached the disk, so before any message: nothing to keep, and its
    // index is free again.
    result.empty = true;
    fs::remove(active_file);
    sync_directory(active_file.parent_path());
    return result;
  }
  require(!fs::exists(result.file), "cannot complete " + active_file.string() + ": " + result.file.string() +
                                        " exists already (two files of one index: move one away)");
  if (read.complete) {
    // Closed, but killed before the rename: nothing to recover.
    result.was_complete = true;
    result.report.chunks = read.chunks;
    result.report.messages = read.messages;
    rename_durably(active_file, result.file);
  } else {
    const fs::path recovering = fs::path(final_name + ".recovering");
    result.report = mcap::recover(active_file.string(), recovering.string(), options);
    rename_durably(recovering, result.file);
    fs::remove(active_file);
  }
  write_sidecar(result.file, sha256_of_file(result.file));
  return result;
}

struct ChainWriter::OpenFile {
  std::unique_ptr<mcap::Writer> writer;
  fs::path final_path;
  fs::path active_path;
  std::chrono::steady_clock::time_point opened_at;
  std::vector<std::uint16_t> channel_ids;
};

ChainWriter::ChainWriter(ChainOptions options, std::vector<ChannelSpec> channels)
    : options_(std::move(options)), channels_(std::move(channels)), sequences_(channels_.size(), 0) {
  options_.mcap.profile = kProfile;
  std::error_code error;
  fs::create_directories(options_.directory, error);
  require(!error, "cannot create the recording directory " + options_.directory.string() + ": " + error.message());

  lock_ = std::make_unique<DirectoryLock>(options_.directory);

  std::vector<fs::path> active_files;
  for (const fs::directory_entry& entry : fs::directory_iterator(options_.directory)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > 12 && name.compare(name.size() - 12, 12, ".mcap.active") == 0) {
      active_files.push_back(entry.path());
    }
  }
  std::sort(active_files.begin(), active_files.end());
  for (const fs::path& file : active_files) recovered_.push_back(complete_active_file(file, options_.mcap));
  const std::vector<fs::path> existing = chain_files(options_.directory);
  if (!existing.empty()) {
    const fs::path& newest = existing.back();
    next_index_ = *index_in_name(newest) + 1;
    previous_file_ = newest.filename().string();
    const std::optional<Sidecar> sidecar = read_sidecar(newest);
    previous_sha256_ = sidecar ? sidecar->sha256 : sha256_of_file(newest);
    if (!sidecar) write_sidecar(newest, previous_sha256_);
  }
  open_next();
}

ChainWriter::~ChainWriter() {
  try {
    close();
  } catch (const std::exception&) {
    // Destructors do not throw; close() reports.
  }
}

void ChainWriter::open_next() {
  auto file = std::make_unique<OpenFile>();
  const std::time_t now = std::time(nullptr);
  char index[24];
  std::snprintf(index, sizeof index, "%06llu", static_cast<unsigned long long>(next_index_));
  file->final_path = options_.directory / ("deflash-" + std::string(index) + "-" + utc_stamp(now, "%Y%m%dT%H%M%SZ") + ".mcap");
  file->active_path = fs::path(file->final_path.string() + ".active");
  file->writer = std::make_unique<mcap::Writer>(file->active_path.string(), options_.mcap);
  file->opened_at = std::chrono::steady_clock::now();

  file->writer->add_metadata({kChainRecord,
                              {{"index", std::to_string(next_index_)},
                               {"previous_file", previous_file_},
                               {"previous_sha256", previous_sha256_},
                               {"recorder", options_.recorder_id},
                               {"opened_at_utc", utc_stamp(now, "%Y-%m-%dT%H:%M:%SZ")}}});
  std::map<std::string, std::uint16_t> schema_ids;
  for (const ChannelSpec& channel : channels_) {
    auto [it, added] = schema_ids.try_emplace(channel.schema_name, 0);
    if (added) {
      it->second = file->writer->add_schema(
          channel.schema_name, channel.schema_encoding,
          std::vector<std::uint8_t>(channel.schema_text.begin(), channel.schema_text.end()));
    }
    file->channel_ids.push_back(
        file->writer->add_channel(it->second, channel.topic, channel.message_encoding, channel.metadata));
  }
  open_ = std::move(file);
}

void ChainWriter::close_current() {
  if (!open_) return;
  std::unique_ptr<OpenFile> file = std::move(open_);
  file->writer->close();
  const std::string sha256 = sha256_of_file(file->active_path);
  // The digest first: a file under its closed name always has one (complete_active_file redoes both).
  require(!fs::exists(file->final_path), "cannot close " + file->active_path.string() + ": " +
                                             file->final_path.string() + " exists already");
  write_sidecar(file->final_path, sha256);
  rename_durably(file->active_path, file->final_path);
  previous_file_ = file->final_path.filename().string();
  previous_sha256_ = sha256;
  closed_files_.push_back(file->final_path);
  ++next_index_;
  if (options_.on_closed) options_.on_closed(file->final_path, sha256);
}

void ChainWriter::write(std::size_t channel, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                        const std::uint8_t* data, std::size_t size) {
  require(channel < channels_.size(), "recording: no channel " + std::to_string(channel));
  require(open_ != nullptr, "recording: write after close");
  rotate_if_due();
  open_->writer->write({open_->channel_ids[channel], sequences_[channel]++, log_time_ns, publish_time_ns, data, size});
  ++messages_written_;
  bytes_written_ += size;
}

void ChainWriter::rotate_if_due() {
  if (!open_) return;
  const bool too_big = open_->writer->size_bytes() >= options_.max_file_bytes;
  const bool too_old = std::chrono::steady_clock::now() - open_->opened_at >= options_.max_file_duration;
  if ((too_big || too_old) && open_->writer->statistics().message_count > 0) rotate();
}

void ChainWriter::rotate() {
  close_current();
  open_next();
}

void ChainWriter::flush() {
  if (open_) open_->writer->flush_chunk();
}

void ChainWriter::close() { close_current(); }

bool ChainVerdict::ok() const noexcept {
  if (!problems.empty()) return false;
  return std::all_of(files.begin(), files.end(), [](const FileVerdict& file) { return file.problems.empty(); });
}

namespace {

// The checks of one file on its own: structure and CRCs, digest against its .sha256. Sets `record` to its
// chain record when it has one.
FileVerdict check_file(const fs::path& file, std::optional<ChainRecord>& record) {
  FileVerdict file_verdict;
  file_verdict.file = file;
  mcap::ReadCallbacks callbacks;
  callbacks.on_metadata = [&](const mcap::Metadata& metadata) {
    if (!record) record = chain_record_of(metadata);
  };
  try {
    const mcap::ReadReport read = mcap::read(file.string(), callbacks);
    for (const std::string& problem : read.problems) file_verdict.problems.push_back(problem);
    file_verdict.messages = read.messages;
  } catch (const std::exception& error) {
    file_verdict.problems.push_back(error.what());
  }
  file_verdict.sha256 = sha256_of_file(file);
  const std::optional<Sidecar> sidecar = read_sidecar(file);
  if (!sidecar) {
    file_verdict.problems.push_back("no readable " + sidecar_of(file).filename().string() + ": its digest is unknown");
  } else if (sidecar->sha256 != file_verdict.sha256) {
    file_verdict.problems.push_back("its SHA-256 " + file_verdict.sha256 + " differs from the one recorded when it "
                                    "was closed, " + sidecar->sha256 + ": the file was changed");
  } else if (sidecar->name != file.filename().string()) {
    file_verdict.problems.push_back("its .sha256 was written for " + sidecar->name + ": the file was renamed");
  }
  return file_verdict;
}

}  // namespace

std::vector<std::string> integrity_problems(const std::vector<fs::path>& files) {
  std::vector<std::string> problems;
  for (const fs::path& file : files) {
    std::optional<ChainRecord> record;
    for (const std::string& problem : check_file(file, record).problems) {
      problems.push_back(file.filename().string() + ": " + problem);
    }
  }
  return problems;
}

ChainVerdict verify(const fs::path& directory, const std::string& known_head_sha256) {
  ChainVerdict verdict;
  require(fs::is_directory(directory), directory.string() + " is not a directory");
  std::vector<std::optional<ChainRecord>> records;
  for (const fs::path& file : chain_files(directory)) {
    std::optional<ChainRecord> record;
    FileVerdict file_verdict = check_file(file, record);
    if (!record) {
      file_verdict.problems.push_back(std::string("no ") + kChainRecord + " record: not a file of this chain");
    } else {
      file_verdict.index = record->index;
      if (record->index != *index_in_name(file)) {
        file_verdict.problems.push_back("named as file #" + std::to_string(*index_in_name(file)) +
                                        " but its chain record says #" + std::to_string(record->index) +
                                        ": renamed or reordered");
      }
    }
    records.push_back(record);
    verdict.files.push_back(std::move(file_verdict));
  }

  for (std::size_t i = 0; i < verdict.files.size(); ++i) {
    if (!records[i]) continue;
    FileVerdict& file = verdict.files[i];
    const ChainRecord& record = *records[i];
    if (i == 0) {
      if (record.index != 1 || !record.previous_file.empty()) {
        file.problems.push_back("the chain starts at file #" + std::to_string(record.index) + ", which follows " +
                                (record.previous_file.empty() ? std::string("nothing") : record.previous_file) +
                                ": the files before it are missing (removed, or archived elsewhere)");
      }
      continue;
    }
    const FileVerdict& before = verdict.files[i - 1];
    if (records[i - 1] && record.index != records[i - 1]->index + 1) {
      if (record.index > records[i - 1]->index + 1) {
        file.problems.push_back(std::to_string(record.index - records[i - 1]->index - 1) +
                                " file(s) of the chain are missing between " + before.file.filename().string() +
                                " and this one: removed");
      } else {
        file.problems.push_back("file #" + std::to_string(record.index) + " comes after file #" +
                                std::to_string(records[i - 1]->index) + ": reordered");
      }
    }
    if (record.previous_file != before.file.filename().string()) {
      file.problems.push_back("it follows " + record.previous_file + ", but the file before it is " +
                              before.file.filename().string() + ": removed, renamed or reordered");
    } else if (record.previous_sha256 != before.sha256) {
      file.problems.push_back("it records " + record.previous_file + " with SHA-256 " + record.previous_sha256 +
                              ", but that file's digest is " + before.sha256 + ": the file before it was changed");
    }
  }

  if (verdict.files.empty()) verdict.problems.push_back("no recording files in " + directory.string());
  else verdict.head_sha256 = verdict.files.back().sha256;
  if (!known_head_sha256.empty() &&
      std::none_of(verdict.files.begin(), verdict.files.end(),
                   [&](const FileVerdict& file) { return file.sha256 == known_head_sha256; })) {
    verdict.problems.push_back("no file has the known head digest " + known_head_sha256 +
                               ": the newest files were removed, replaced or renamed");
  }
  for (const fs::directory_entry& entry : fs::directory_iterator(directory)) {
    const std::string name = entry.path().filename().string();
    if (name.size() > 12 && name.compare(name.size() - 12, 12, ".mcap.active") == 0) {
      verdict.warnings.push_back(name + " is still open: being written, or left by a killed recorder "
                                 "(`deflash-recorder recover` completes it)");
    }
  }
  return verdict;
}

}  // namespace deflash::audit
