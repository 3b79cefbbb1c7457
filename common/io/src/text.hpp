#pragma once
// Text handling shared by the PLY and PCD codecs: lines with their numbers, whitespace-separated words,
// locale-independent number parsing and shortest round-trip float formatting.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "scalar_type.hpp"

namespace deflash::io::detail {

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// Walks text line by line (LF or CRLF), keeping the 1-based line number that messages quote.
class LineCursor {
 public:
  LineCursor(std::string_view text, std::size_t first_line_number)
      : text_(text), next_line_number_(first_line_number) {}

  // The next line without its line break; false at the end of the text.
  bool next_line(std::string_view& line) {
    if (position_ >= text_.size()) return false;
    const std::size_t end = text_.find('\n', position_);
    const std::size_t stop = end == std::string_view::npos ? text_.size() : end;
    line = text_.substr(position_, stop - position_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    position_ = end == std::string_view::npos ? text_.size() : end + 1;
    line_number_ = next_line_number_++;
    return true;
  }

  // The next line holding anything but whitespace.
  bool next_nonblank_line(std::string_view& line) {
    while (next_line(line))
      for (char c : line)
        if (!is_blank(c)) return true;
    return false;
  }

  std::size_t line_number() const { return line_number_; }  // of the line last returned
  std::size_t offset() const { return position_; }          // first byte after the line last returned
  std::size_t bytes_left() const { return text_.size() - position_; }

 private:
  std::string_view text_;
  std::size_t position_ = 0;
  std::size_t next_line_number_;
  std::size_t line_number_ = 0;
};

// The whitespace-separated words of one line.
class WordCursor {
 public:
  WordCursor() = default;
  explicit WordCursor(std::string_view line) : line_(line) {}

  bool next(std::string_view& word) {
    while (position_ < line_.size() && is_blank(line_[position_])) ++position_;
    if (position_ == line_.size()) return false;
    const std::size_t start = position_;
    while (position_ < line_.size() && !is_blank(line_[position_])) ++position_;
    word = line_.substr(start, position_ - start);
    return true;
  }

  // What follows the words taken so far, without surrounding whitespace.
  std::string_view rest() const {
    std::string_view rest = line_.substr(position_);
    while (!rest.empty() && is_blank(rest.front())) rest.remove_prefix(1);
    while (!rest.empty() && is_blank(rest.back())) rest.remove_suffix(1);
    return rest;
  }

 private:
  std::string_view line_;
  std::size_t position_ = 0;
};

std::vector<std::string_view> split_words(std::string_view line);

// Text quoted in a message: cut to a readable length, unprintable bytes (garbage files) shown as '?'.
std::string excerpt(std::string_view text);

enum class ParsedNumber { Ok, NotANumber, OutOfRange };

// A value of the given type written as text. Integer types take integers only and are range checked;
// floating point takes what C's strtod would (nan and inf included) except hexadecimal, and values
// beyond the type's range become +-inf or 0 as the C library would round them.
ParsedNumber parse_number(std::string_view word, ScalarType type, double& value);
ParsedNumber parse_integer(std::string_view word, ScalarType type, std::int64_t& value);
ParsedNumber parse_unsigned(std::string_view word, std::uint64_t& value);

// Shortest text that reads back as the same float; NaN as "nan".
void append_float(std::string& out, float value);

}  // namespace deflash::io::detail
