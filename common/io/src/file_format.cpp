#include "deflash/io/file_format.hpp"

#include <algorithm>
#include <cctype>

#include "deflash/core/error.hpp"
#include "file_access.hpp"

namespace deflash::io {

const char* extension_of(FileFormat format) {
  switch (format) {
    case FileFormat::Ply: return ".ply";
    case FileFormat::Pcd: return ".pcd";
    case FileFormat::Stl: return ".stl";
  }
  return "";
}

std::optional<FileFormat> format_by_extension(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  for (const FileFormat format : {FileFormat::Ply, FileFormat::Pcd, FileFormat::Stl})
    if (extension == extension_of(format)) return format;
  return std::nullopt;
}

FileFormat require_format(const std::filesystem::path& path, std::initializer_list<FileFormat> accepted,
                          const std::string& kind) {
  const std::optional<FileFormat> format = format_by_extension(path);
  if (format && std::find(accepted.begin(), accepted.end(), *format) != accepted.end()) return *format;
  std::string expected;
  std::size_t i = 0;
  for (const FileFormat one : accepted) {
    if (i > 0) expected += i + 1 == accepted.size() ? " or " : ", ";
    expected += extension_of(one);
    ++i;
  }
  const std::string label = detail::file_label(path);
  if (path.extension().empty())
    throw Error(label + ": no file extension to choose a " + kind + " format by (expected " + expected + ")");
  throw Error(label + ": unknown " + kind + " file extension '" + path.extension().string() + "' (expected " +
              expected + ")");
}

}  // namespace deflash::io
