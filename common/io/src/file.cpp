#include "deflash/io/file.hpp"

#include "file_access.hpp"

namespace deflash::io {

void write_file_atomically(const std::filesystem::path& path, std::string_view bytes) {
  detail::write_file_atomically(path, bytes);
}

}  // namespace deflash::io
