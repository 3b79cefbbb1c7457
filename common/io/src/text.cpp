#include "text.hpp"

#include <charconv>
#include <cmath>
#include <limits>
#include <system_error>

namespace deflash::io::detail {
namespace {

// from_chars rejects a leading '+', which C's strtod and many writers accept.
std::string_view without_plus(std::string_view word) {
  if (word.size() > 1 && word.front() == '+' && word[1] != '-' && word[1] != '+') word.remove_prefix(1);
  return word;
}

template <typename Real>
ParsedNumber parse_real(std::string_view word, Real& value) {
  const char* first = word.data();
  const char* last = first + word.size();
  auto [end, error] = std::from_chars(first, last, value);
  if (error == std::errc() && end == last) return ParsedNumber::Ok;
  if (error == std::errc::invalid_argument || end != last) return ParsedNumber::NotANumber;
  // Out of range: from_chars leaves the value unset for overflow and for underflow alike. A wider type
  // tells which, and narrowing then gives what strtod would (+-inf or a denormal / signed zero).
  long double wide = 0;
  const std::from_chars_result widened = std::from_chars(first, last, wide);
  if (widened.ec != std::errc() || widened.ptr != last) return ParsedNumber::OutOfRange;
  const long double max = std::numeric_limits<Real>::max();
  if (wide > max)
    value = std::numeric_limits<Real>::infinity();
  else if (wide < -max)
    value = -std::numeric_limits<Real>::infinity();
  else
    value = static_cast<Real>(wide);
  return ParsedNumber::Ok;
}

bool integer_in_range(ScalarType type, std::int64_t value) {
  switch (type) {
    case ScalarType::Int8:
      return value >= INT8_MIN && value <= INT8_MAX;
    case ScalarType::UInt8:
      return value >= 0 && value <= UINT8_MAX;
    case ScalarType::Int16:
      return value >= INT16_MIN && value <= INT16_MAX;
    case ScalarType::UInt16:
      return value >= 0 && value <= UINT16_MAX;
    case ScalarType::Int32:
      return value >= INT32_MIN && value <= INT32_MAX;
    case ScalarType::UInt32:
      return value >= 0 && value <= std::int64_t(UINT32_MAX);
    case ScalarType::Int64:
      return true;
    case ScalarType::UInt64:
      return value >= 0;
    default:
      return false;
  }
}

}  // namespace

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> words;
  WordCursor cursor(line);
  std::string_view word;
  while (cursor.next(word)) words.push_back(word);
  return words;
}

std::string excerpt(std::string_view text) {
  constexpr std::size_t longest = 40;
  std::string shown;
  for (std::size_t i = 0; i < text.size() && i < longest; ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    shown += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (text.size() > longest) shown += "...";
  return shown;
}

ParsedNumber parse_integer(std::string_view word, ScalarType type, std::int64_t& value) {
  word = without_plus(word);
  const char* last = word.data() + word.size();
  if (type == ScalarType::UInt64) {
    std::uint64_t unsigned_value = 0;
    const ParsedNumber parsed = parse_unsigned(word, unsigned_value);
    if (parsed != ParsedNumber::Ok) return parsed;
    if (unsigned_value > std::uint64_t(std::numeric_limits<std::int64_t>::max())) return ParsedNumber::OutOfRange;
    value = static_cast<std::int64_t>(unsigned_value);
    return ParsedNumber::Ok;
  }
  auto [end, error] = std::from_chars(word.data(), last, value);
  if (error == std::errc::result_out_of_range && end == last) return ParsedNumber::OutOfRange;
  if (error != std::errc() || end != last) return ParsedNumber::NotANumber;
  return integer_in_range(type, value) ? ParsedNumber::Ok : ParsedNumber::OutOfRange;
}

ParsedNumber parse_unsigned(std::string_view word, std::uint64_t& value) {
  word = without_plus(word);
  const char* last = word.data() + word.size();
  auto [end, error] = std::from_chars(word.data(), last, value);
  if (error == std::errc::result_out_of_range && end == last) return ParsedNumber::OutOfRange;
  if (error != std::errc() || end != last) return ParsedNumber::NotANumber;
  return ParsedNumber::Ok;
}

ParsedNumber parse_number(std::string_view word, ScalarType type, double& value) {
  word = without_plus(word);
  if (type == ScalarType::Float32) {
    // Parsed as float directly: decimal -> double -> float can round differently than decimal -> float.
    float single = 0;
    const ParsedNumber parsed = parse_real(word, single);
    value = single;
    return parsed;
  }
  if (type == ScalarType::Float64) return parse_real(word, value);
  std::int64_t integer = 0;
  const ParsedNumber parsed = parse_integer(word, type, integer);
  value = static_cast<double>(integer);
  return parsed;
}

void append_float(std::string& out, float value) {
  if (std::isnan(value)) {
    out += "nan";
    return;
  }
  char buffer[32];
  const auto [end, error] = std::to_chars(buffer, buffer + sizeof buffer, value);
  (void)error;  // 32 characters hold any float
  out.append(buffer, end);
}

}  // namespace deflash::io::detail
