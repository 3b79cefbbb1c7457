#pragma once
// Whole-file reads and all-or-nothing writes, with errors that name the file.
#include <filesystem>
#include <string>
#include <string_view>

namespace deflash::io::detail {

// How error messages name a file: the path as the caller gave it.
std::string file_label(const std::filesystem::path& path);

// The whole file in one buffer: the parsers then work on memory, never on a stream.
std::string read_file_bytes(const std::filesystem::path& path);

// Writes to a unique temporary file in the target's directory, flushes it to disk and renames it over
// the target; on any failure the temporary file is removed and Error is thrown.
void write_file_atomically(const std::filesystem::path& path, std::string_view bytes);

}  // namespace deflash::io::detail
