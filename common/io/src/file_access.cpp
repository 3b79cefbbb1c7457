#include "file_access.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <system_error>

#include "deflash/core/error.hpp"

namespace deflash::io::detail {
namespace {

std::string errno_text(int error_number) { return std::system_category().message(error_number); }

// Closes the descriptor on every path out of a function; close errors on reads do not matter.
class FileDescriptor {
 public:
  explicit FileDescriptor(int fd) : fd_(fd) {}
  FileDescriptor(const FileDescriptor&) = delete;
  FileDescriptor& operator=(const FileDescriptor&) = delete;
  ~FileDescriptor() {
    if (fd_ >= 0) ::close(fd_);
  }
  int get() const { return fd_; }
  // For writes, where a failing close can mean lost data and must be reported.
  int release() {
    const int fd = fd_;
    fd_ = -1;
    return fd;
  }

 private:
  int fd_;
};

std::filesystem::path unique_sibling(const std::filesystem::path& path) {
  static std::atomic<unsigned long> counter{0};
  const std::filesystem::path directory = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  return directory / ("." + path.filename().string() + ".tmp." + std::to_string(::getpid()) + "." +
                      std::to_string(counter.fetch_add(1)));
}

}  // namespace

std::string file_label(const std::filesystem::path& path) { return path.string(); }

std::string read_file_bytes(const std::filesystem::path& path) {
  const std::string label = file_label(path);
  FileDescriptor file(::open(path.c_str(), O_RDONLY | O_CLOEXEC));
  if (file.get() < 0) throw Error(label + ": cannot open file: " + errno_text(errno));
  struct stat status {};
  if (::fstat(file.get(), &status) != 0) throw Error(label + ": cannot read file: " + errno_text(errno));
  if (S_ISDIR(status.st_mode)) throw Error(label + ": cannot read file: it is a directory");

  std::string bytes;
  // st_size is only a hint (pipes report 0, a file may grow while read): read on until end of file.
  std::size_t capacity = S_ISREG(status.st_mode) ? static_cast<std::size_t>(status.st_size) + 1 : 65536;
  bytes.resize(capacity);
  std::size_t filled = 0;
  for (;;) {
    if (filled == bytes.size()) bytes.resize(bytes.size() * 2);
    const ssize_t got = ::read(file.get(), bytes.data() + filled, bytes.size() - filled);
    if (got < 0) {
      if (errno == EINTR) continue;
      throw Error(label + ": cannot read file: " + errno_text(errno));
    }
    if (got == 0) break;
    filled += static_cast<std::size_t>(got);
  }
  bytes.resize(filled);
  return bytes;
}

void write_file_atomically(const std::filesystem::path& path, std::string_view bytes) {
  const std::string label = file_label(path);
  if (!path.has_filename()) throw Error(label + ": cannot write: the path names no file");
  const std::filesystem::path temporary = unique_sibling(path);
  FileDescriptor file(::open(temporary.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666));
  if (file.get() < 0)
    throw Error(label + ": cannot create temporary file '" + temporary.string() + "': " + errno_text(errno));

  auto fail = [&](const std::string& what, int error_number) {
    const int fd = file.release();
    if (fd >= 0) ::close(fd);
    ::unlink(temporary.c_str());
    throw Error(label + ": " + what + ": " + errno_text(error_number));
  };

  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t put = ::write(file.get(), bytes.data() + written, bytes.size() - written);
    if (put < 0) {
      if (errno == EINTR) continue;
      fail("cannot write", errno);
    }
    written += static_cast<std::size_t>(put);
  }
  // Without the flush a crash shortly after the rename could leave the target empty.
  if (::fsync(file.get()) != 0) fail("cannot flush to disk", errno);
  if (::close(file.release()) != 0) fail("cannot close", errno);
  if (::rename(temporary.c_str(), path.c_str()) != 0) fail("cannot rename the temporary file over it", errno);
}

}  // namespace deflash::io::detail
