#include "height_grid.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>
#include <system_error>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"

namespace deflash::profile::detail {
namespace {

constexpr float kMissing = std::numeric_limits<float>::quiet_NaN();

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\r')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\r')) text.remove_suffix(1);
  return text;
}

bool is_nan_word(std::string_view text) {
  return text.size() == 3 && (text[0] == 'n' || text[0] == 'N') && (text[1] == 'a' || text[1] == 'A') &&
         (text[2] == 'n' || text[2] == 'N');
}

// A ';' in the first profile means ';'-separated (then ',' may be a decimal comma, which must fail loudly
// rather than double the value count); otherwise tab, otherwise ','.
char detect_separator(std::string_view first_profile) {
  if (first_profile.find(';') != std::string_view::npos) return ';';
  if (first_profile.find('\t') != std::string_view::npos) return '\t';
  return ',';
}

// Value of one field; `where` is "<file>:<line>:<column>".
float parse_field(std::string_view field, const std::string& where) {
  const std::string_view text = trim(field);
  if (text.empty() || is_nan_word(text)) return kMissing;
  std::string_view digits = text;
  if (digits.front() == '+') digits.remove_prefix(1);
  double value = 0;
  const auto [end, error] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
  if (error != std::errc() || end != digits.data() + digits.size() || digits.empty())
    throw Error(where + ": '" + std::string(text) + "' is not a number (Z in mm; empty or nan for a missing cell)");
  if (!std::isfinite(value) || std::fabs(value) > double(std::numeric_limits<float>::max()))
    throw Error(where + ": '" + std::string(text) + "' is not a finite Z (use empty or nan for a missing cell)");
  return static_cast<float>(value);
}

std::string depth_name(int depth) {
  switch (depth) {
    case CV_8U: return "8-bit unsigned";
    case CV_8S: return "8-bit signed";
    case CV_16U: return "16-bit unsigned";
    case CV_16S: return "16-bit signed";
    case CV_32S: return "32-bit integer";
    case CV_32F: return "32-bit float";
    case CV_64F: return "64-bit float";
    default: return "unknown depth";
  }
}

}  // namespace

std::string read_text(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  require(bool(in), path.string() + ": cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  require(!in.bad(), path.string() + ": cannot read the file");
  return text.str();
}

HeightGrid read_csv_grid(const std::filesystem::path& path) {
  const std::string label = path.string();
  const std::string text = read_text(path);
  HeightGrid grid;
  char separator = 0;
  std::size_t line_number = 0;
  std::size_t first_profile_line = 0;
  std::size_t line_begin = 0;
  while (line_begin < text.size()) {
    std::size_t line_end = text.find('\n', line_begin);
    if (line_end == std::string::npos) line_end = text.size();
    const std::string_view line(text.data() + line_begin, line_end - line_begin);
    line_begin = line_end + 1;
    ++line_number;
    if (trim(line).empty() || line.front() == '#') continue;
    if (separator == 0) {
      separator = detect_separator(line);
      first_profile_line = line_number;
    }
    const std::string line_label = label + ":" + std::to_string(line_number);
    std::size_t values = 0;
    std::size_t field_begin = 0;
    for (;;) {
      std::size_t field_end = line.find(separator, field_begin);
      const bool last = field_end == std::string_view::npos;
      if (last) field_end = line.size();
      grid.z_mm.push_back(parse_field(line.substr(field_begin, field_end - field_begin),
                                      line_label + ":" + std::to_string(field_begin + 1)));
      ++values;
      if (last) break;
      field_begin = field_end + 1;
    }
    if (grid.height == 0) {
      require(values <= std::numeric_limits<std::uint32_t>::max(), line_label + ": too many values in one profile");
      grid.width = static_cast<std::uint32_t>(values);
    } else if (values != grid.width) {
      throw Error(line_label + ": " + std::to_string(values) + " values, the first profile has " +
                  std::to_string(grid.width) + " (line " + std::to_string(first_profile_line) +
                  "); every profile of a grid has the same number of points");
    }
    require(grid.height < std::numeric_limits<std::uint32_t>::max(), line_label + ": too many profiles");
    ++grid.height;
  }
  require(grid.height > 0, label + ": no profile in the file (every line is empty or a '#' comment)");
  return grid;
}

HeightGrid read_image_grid(const std::filesystem::path& path, const ImageScale& scale) {
  const std::string label = path.string();
  std::error_code error;
  require(std::filesystem::is_regular_file(path, error), label + ": cannot open the file (no such file)");
  const cv::Mat image = cv::imread(path.string(), cv::IMREAD_UNCHANGED);
  require(!image.empty(), label + ": cannot read the file as an image (damaged, or not a PNG/TIFF)");
  if (image.depth() != CV_16U || image.channels() != 1)
    throw Error(label + ": " + depth_name(image.depth()) + " image with " + std::to_string(image.channels()) +
                " channel(s); a height grid needs 16-bit single channel (one Z count per cell)");
  HeightGrid grid;
  grid.width = static_cast<std::uint32_t>(image.cols);
  grid.height = static_cast<std::uint32_t>(image.rows);
  grid.z_mm.resize(std::size_t(grid.width) * grid.height);
  for (int row = 0; row < image.rows; ++row) {
    const auto* counts = image.ptr<std::uint16_t>(row);
    float* z = grid.z_mm.data() + std::size_t(row) * grid.width;
    for (int column = 0; column < image.cols; ++column) {
      const std::uint32_t count = counts[column];
      z[column] = count == scale.invalid_count
                      ? kMissing
                      : static_cast<float>(count * scale.z_scale_mm_per_count + scale.z_offset_mm);
    }
  }
  return grid;
}

std::string encode_csv_grid(const HeightGrid& grid) {
  std::string text;
  text.reserve(grid.z_mm.size() * 9);
  std::array<char, 32> buffer{};
  for (std::uint32_t row = 0; row < grid.height; ++row) {
    for (std::uint32_t column = 0; column < grid.width; ++column) {
      if (column > 0) text += ',';
      const float z = grid.z_mm[std::size_t(row) * grid.width + column];
      if (std::isnan(z)) continue;  // an empty field is a missing cell
      // Shortest spelling that reads back as the same float: the round trip is exact.
      const auto [end, error] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), z);
      require(error == std::errc(), "csv grid: cannot format a value");
      text.append(buffer.data(), end);
    }
    text += '\n';
  }
  return text;
}

std::vector<std::uint8_t> encode_image_grid(const HeightGrid& grid, const ImageScale& scale, const std::string& extension,
                                            const std::string& what) {
  require(grid.width <= std::uint32_t(std::numeric_limits<int>::max()) &&
              grid.height <= std::uint32_t(std::numeric_limits<int>::max()),
          what + ": grid too large for an image");
  cv::Mat image(static_cast<int>(grid.height), static_cast<int>(grid.width), CV_16UC1);
  const double lowest_mm = scale.z_offset_mm + scale.z_scale_mm_per_count;
  const double highest_mm = scale.z_offset_mm + 65535.0 * scale.z_scale_mm_per_count;
  for (std::uint32_t row = 0; row < grid.height; ++row) {
    auto* counts = image.ptr<std::uint16_t>(static_cast<int>(row));
    for (std::uint32_t column = 0; column < grid.width; ++column) {
      const float z = grid.z_mm[std::size_t(row) * grid.width + column];
      if (std::isnan(z)) {
        counts[column] = 0;
        continue;
      }
      const double count = std::round((double(z) - scale.z_offset_mm) / scale.z_scale_mm_per_count);
      if (!(count >= 1 && count <= 65535))
        throw Error(what + ": cell (row " + std::to_string(row) + ", column " + std::to_string(column) + "): z " +
                    format_number(z) + " mm gives count " + format_number(count) +
                    ", outside 1..65535 (0 marks a missing cell); with z_scale_mm_per_count " +
                    format_number(scale.z_scale_mm_per_count) + " and z_offset_mm " +
                    format_number(scale.z_offset_mm) + " the usable z range is " + format_number(lowest_mm) +
                    " .. " + format_number(highest_mm) + " mm");
      counts[column] = static_cast<std::uint16_t>(count);
    }
  }
  std::vector<std::uint8_t> bytes;
  require(cv::imencode(extension, image, bytes), what + ": " + extension + " encoding failed");
  return bytes;
}

}  // namespace deflash::profile::detail
