#include "deflash/io/data_roots.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <optional>

#include "deflash/core/error.hpp"

namespace deflash::io {
namespace fs = std::filesystem;

namespace {

std::string quoted(const std::string& what, const std::string& location) { return what + " '" + location + "'"; }

// Whether `path` (resolved) lies strictly inside `root` (resolved).
bool strictly_inside(const fs::path& path, const fs::path& root) {
  const fs::path relative = path.lexically_relative(root);
  return !relative.empty() && *relative.begin() != ".." && relative != ".";
}

// The roots as they really are (links resolved); roots that do not resolve are left out.
std::vector<fs::path> resolved_roots(const std::vector<fs::path>& roots) {
  std::vector<fs::path> resolved;
  for (const fs::path& root : roots) {
    std::error_code error;
    fs::path canonical = fs::canonical(root, error);
    if (!error) resolved.push_back(std::move(canonical));
  }
  return resolved;
}

std::optional<fs::path> root_containing(const fs::path& path, const std::vector<fs::path>& resolved) {
  for (const fs::path& root : resolved)
    if (strictly_inside(path, root)) return root;
  return std::nullopt;
}

std::string root_list(const std::vector<fs::path>& resolved) {
  std::string list;
  for (const fs::path& root : resolved) list += (list.empty() ? "" : ", ") + root.string();
  return list.empty() ? "none resolves" : list;
}

}  // namespace

fs::path resolve_inside(const std::string& location, const std::vector<fs::path>& roots, const std::string& what) {
  require(!location.empty(), what + ": no file named");
  require(!roots.empty(), quoted(what, location) + ": no data roots are configured, so no file may be read");
  fs::path candidate(location);
  if (candidate.is_relative()) {
    for (const fs::path& root : roots) {
      std::error_code ignored;
      if (fs::exists(root / candidate, ignored)) {
        candidate = root / candidate;
        break;
      }
    }
    if (candidate.is_relative()) candidate = roots.front() / candidate;
  }
  std::error_code error;
  const fs::path resolved = fs::weakly_canonical(candidate, error);
  require(!error, quoted(what, location) + ": " + error.message());
  const std::vector<fs::path> inside = resolved_roots(roots);
  if (!root_containing(resolved, inside))
    throw Error(quoted(what, location) + " is outside the data roots (" + root_list(inside) + "): refused");
  require(fs::is_regular_file(resolved, error),
          quoted(what, location) + " does not exist or is no regular file (looked at " + resolved.string() + ")");
  return resolved;
}

FileInside::~FileInside() {
  if (fd_ >= 0) ::close(fd_);
}

fs::path FileInside::descriptor_path() const { return fs::path("/proc/self/fd") / std::to_string(fd_); }

FileInside open_resolved_inside(const fs::path& resolved, const std::vector<fs::path>& roots, const std::string& what) {
  const std::string name = quoted(what, resolved.string());
  const int fd = ::open(resolved.c_str(), O_RDONLY | O_NOFOLLOW | O_CLOEXEC | O_NOCTTY);
  if (fd < 0) {
    const int code = errno;
    throw Error(name + ": cannot open: " +
                (code == ELOOP ? std::string("it was replaced by a symbolic link") : std::strerror(code)));
  }
  FileInside file(resolved, fd);  // closes on every error below
  struct stat info {};
  require(::fstat(fd, &info) == 0 && S_ISREG(info.st_mode), name + ": what was opened is no regular file");
  // Where the opened file really is, whatever happened to the names on the way.
  std::error_code error;
  const fs::path opened = fs::read_symlink(file.descriptor_path(), error);
  require(!error, name + ": cannot tell where the opened file is: " + error.message());
  const std::vector<fs::path> inside = resolved_roots(roots);
  if (!root_containing(opened, inside))
    throw Error(name + ": the file opened is " + opened.string() + ", outside the data roots (" + root_list(inside) +
                "): refused");
  return file;
}

FileInside open_inside(const std::string& location, const std::vector<fs::path>& roots, const std::string& what) {
  return open_resolved_inside(resolve_inside(location, roots, what), roots, what);
}

}  // namespace deflash::io
