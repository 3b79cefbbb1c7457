#include "deflash/profile/profile_scan.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <optional>
#include <sstream>
#include <system_error>

#include <yaml-cpp/yaml.h>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "deflash/core/median.hpp"
#include "deflash/io/file.hpp"
#include "deflash/io/point_cloud_io.hpp"
#include "height_grid.hpp"

namespace deflash::profile {
namespace {

constexpr const char* kFormat = "deflash.profile-scan/1";
constexpr const char* kFrameId = "scan";
// How far a point may lie from its cell's nominal position for the cloud to be written as a height grid:
// well below any scanner's pitch, well above float rounding of coordinates of a few hundred mm.
constexpr double kGridToleranceMm = 1e-3;
// Scan speed / profile rate and y pitch given together must describe the same scan.
constexpr double kPitchAgreement = 0.01;
// Rows named in an "too many empty profiles" error: enough to see the pattern (a block, every other row).
constexpr std::size_t kRowsNamed = 8;

constexpr std::array<const char*, 15> kKnownKeys = {
    "format",      "data",        "width",           "height",          "x_pitch_mm",
    "y_pitch_mm",  "x_origin_mm", "y_origin_mm",     "z_scale_mm_per_count", "z_offset_mm",
    "invalid_count", "scan_speed_mm_s", "profile_rate_hz", "point_rate_hz", "scanner"};

enum class DataKind { pcd, csv, image };

std::string lower(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return text;
}

std::string extension_of(const std::filesystem::path& path) { return lower(path.extension().string()); }

// Shortest spelling that reads back as the same double, for the descriptor.
std::string exact_number(double value) {
  std::array<char, 64> buffer{};
  const auto [end, error] = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  require(error == std::errc(), "profile scan: cannot format a number");
  return std::string(buffer.data(), end);
}

std::string percent(double fraction) { return format_number(fraction * 100.0) + " %"; }

// ---------------------------------------------------------------------------------------------------------
// Descriptor

struct Descriptor {
  std::filesystem::path data;  // resolved against the descriptor's directory
  DataKind kind = DataKind::pcd;
  std::optional<std::uint32_t> width, height;
  std::optional<double> x_pitch_mm, y_pitch_mm, x_origin_mm, y_origin_mm;
  std::optional<double> z_scale_mm_per_count, z_offset_mm;
  std::optional<std::uint32_t> invalid_count;
  ScanMetadata metadata;  // speed, rates and scanner (pitches are resolved later)
};

class DescriptorReader {
 public:
  DescriptorReader(const YAML::Node& root, std::string label) : root_(root), label_(std::move(label)) {}

  enum class Range { positive, non_negative, any };

  std::optional<double> number(const char* key, Range range) const {
    const YAML::Node node = root_[key];
    if (!node) return std::nullopt;
    double value = 0;
    try {
      require(node.IsScalar(), "");
      value = node.as<double>();
    } catch (const std::exception&) {
      throw Error(label_ + ": " + key + ": expected a number, got '" + YAML::Dump(node) + "'");
    }
    require(std::isfinite(value), label_ + ": " + key + ": expected a finite number, got '" + YAML::Dump(node) + "'");
    if (range == Range::positive)
      require(value > 0, label_ + ": " + key + ": must be > 0, got " + format_number(value));
    if (range == Range::non_negative)
      require(value >= 0, label_ + ": " + key + ": must be >= 0 (0 = unknown), got " + format_number(value));
    return value;
  }

  std::optional<std::uint32_t> count(const char* key, long long min, long long max) const {
    const YAML::Node node = root_[key];
    if (!node) return std::nullopt;
    long long value = 0;
    try {
      require(node.IsScalar(), "");
      value = node.as<long long>();
    } catch (const std::exception&) {
      throw Error(label_ + ": " + key + ": expected a whole number, got '" + YAML::Dump(node) + "'");
    }
    require(value >= min && value <= max, label_ + ": " + key + ": must be " + std::to_string(min) + " .. " +
                                              std::to_string(max) + ", got " + std::to_string(value));
    return static_cast<std::uint32_t>(value);
  }

  std::optional<std::string> text(const char* key) const {
    const YAML::Node node = root_[key];
    if (!node) return std::nullopt;
    require(node.IsScalar(), label_ + ": " + key + ": expected a text, got '" + YAML::Dump(node) + "'");
    return node.Scalar();
  }

 private:
  const YAML::Node& root_;
  std::string label_;
};

Descriptor parse_descriptor(const std::filesystem::path& path) {
  const std::string label = path.string();
  YAML::Node root;
  try {
    root = YAML::Load(detail::read_text(path));
  } catch (const YAML::Exception& e) {
    throw Error(label + ": not valid YAML: " + e.what());
  }
  require(root.IsMap(), label + ": expected a profile-scan descriptor (a mapping with 'format: " +
                            std::string(kFormat) + "' and 'data: FILE')");
  std::vector<std::string> unknown;
  for (const auto& entry : root) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : YAML::Dump(entry.first);
    if (std::find_if(kKnownKeys.begin(), kKnownKeys.end(), [&](const char* k) { return key == k; }) ==
        kKnownKeys.end())
      unknown.push_back(key);
  }
  if (!unknown.empty()) {
    std::string names;
    for (const auto& name : unknown) names += (names.empty() ? "" : ", ") + name;
    std::string known;
    for (const char* k : kKnownKeys) known += (known.empty() ? "" : ", ") + std::string(k);
    throw Error(label + ": unknown key" + (unknown.size() > 1 ? "s " : " ") + names + " (known: " + known + ")");
  }

  const DescriptorReader reader(root, label);
  using Range = DescriptorReader::Range;
  const auto format = reader.text("format");
  require(format.has_value(), label + ": format: missing; a profile-scan descriptor starts with 'format: " +
                                  std::string(kFormat) + "'");
  require(*format == kFormat,
          label + ": format: '" + *format + "' is not a profile-scan descriptor (expected '" + kFormat + "')");
  const auto data = reader.text("data");
  require(data.has_value() && !data->empty(), label + ": data: missing; name the data file (.pcd, .csv, .png, .tif)");

  Descriptor descriptor;
  const std::filesystem::path data_path(*data);
  descriptor.data = data_path.is_absolute() ? data_path : path.parent_path() / data_path;
  const std::string extension = extension_of(data_path);
  if (extension == ".pcd")
    descriptor.kind = DataKind::pcd;
  else if (extension == ".csv")
    descriptor.kind = DataKind::csv;
  else if (extension == ".png" || extension == ".tif" || extension == ".tiff")
    descriptor.kind = DataKind::image;
  else
    throw Error(label + ": data: '" + *data + "' has an unknown extension (expected .pcd, .csv, .png, .tif or .tiff)");

  constexpr long long kMaxCells = std::numeric_limits<std::uint32_t>::max();
  descriptor.width = reader.count("width", 1, kMaxCells);
  descriptor.height = reader.count("height", 1, kMaxCells);
  descriptor.x_pitch_mm = reader.number("x_pitch_mm", Range::positive);
  descriptor.y_pitch_mm = reader.number("y_pitch_mm", Range::positive);
  descriptor.x_origin_mm = reader.number("x_origin_mm", Range::any);
  descriptor.y_origin_mm = reader.number("y_origin_mm", Range::any);
  descriptor.z_scale_mm_per_count = reader.number("z_scale_mm_per_count", Range::positive);
  descriptor.z_offset_mm = reader.number("z_offset_mm", Range::any);
  descriptor.invalid_count = reader.count("invalid_count", 0, 65535);
  descriptor.metadata.scan_speed_mm_s = reader.number("scan_speed_mm_s", Range::non_negative).value_or(0);
  descriptor.metadata.profile_rate_hz = reader.number("profile_rate_hz", Range::non_negative).value_or(0);
  descriptor.metadata.point_rate_hz = reader.number("point_rate_hz", Range::non_negative).value_or(0);
  descriptor.metadata.scanner = reader.text("scanner").value_or("");

  // Keys that do not apply to the data are most likely a mix-up of files: say so rather than ignore them.
  if (descriptor.kind != DataKind::image) {
    for (const char* key : {"z_scale_mm_per_count", "z_offset_mm", "invalid_count"})
      require(!root[key], label + ": " + key + ": applies to png/tiff data only, the data is '" + *data + "'");
  }
  if (descriptor.kind == DataKind::pcd) {
    for (const char* key : {"x_origin_mm", "y_origin_mm"})
      require(!root[key], label + ": " + key + ": applies to csv/png/tiff data only (a pcd's points carry their "
                                               "positions), the data is '" + *data + "'");
  }
  if (descriptor.kind == DataKind::image) {
    require(descriptor.z_scale_mm_per_count.has_value(),
            label + ": z_scale_mm_per_count: missing; a 16-bit image needs it (z = count * scale + offset)");
    require(descriptor.z_offset_mm.has_value(),
            label + ": z_offset_mm: missing; a 16-bit image needs it (z = count * scale + offset)");
  }
  return descriptor;
}

// ---------------------------------------------------------------------------------------------------------
// Grids and metadata

PointCloud cloud_from_grid(const detail::HeightGrid& grid, double x_pitch_mm, double y_pitch_mm, double x_origin_mm,
                           double y_origin_mm) {
  PointCloud cloud;
  cloud.frame_id = kFrameId;
  cloud.grid.width = grid.width;
  cloud.grid.height = grid.height;
  for (std::uint32_t row = 0; row < grid.height; ++row) {
    for (std::uint32_t column = 0; column < grid.width; ++column) {
      const std::size_t cell = std::size_t(row) * grid.width + column;
      const float z = grid.z_mm[cell];
      if (std::isnan(z)) continue;
      cloud.points.push_back({static_cast<float>(x_origin_mm + column * x_pitch_mm),
                              static_cast<float>(y_origin_mm + row * y_pitch_mm), z});
      cloud.grid.cell.push_back(static_cast<std::uint32_t>(cell));
    }
  }
  return cloud;
}

// Median spacing of neighbouring present cells, in the x-y plane (z is the measured height, not the
// pitch), along rows or down columns; 0 when no two neighbours are present.
double median_spacing_mm(const PointCloud& cloud, bool along_rows) {
  const Grid& grid = cloud.grid;
  const std::vector<std::int32_t> index_of_cell = point_index_by_cell(cloud);
  std::vector<double> spacing;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::size_t cell = grid.cell[i];
    std::size_t next = 0;
    if (along_rows) {
      if (grid.column_of(cell) + 1 >= grid.width) continue;
      next = cell + 1;
    } else {
      if (grid.row_of(cell) + 1 >= grid.height) continue;
      next = cell + grid.width;
    }
    const std::int32_t j = index_of_cell[next];
    if (j == kNoPoint) continue;
    const Point3f& a = cloud.points[i];
    const Point3f& b = cloud.points[static_cast<std::size_t>(j)];
    spacing.push_back(std::hypot(double(b.x) - a.x, double(b.y) - a.y));
  }
  return median_of(std::move(spacing));
}

// y pitch from scan speed / profile rate when it is not given.
void complete_pitch(ScanMetadata& metadata) {
  if (metadata.y_pitch_mm == 0 && metadata.scan_speed_mm_s > 0 && metadata.profile_rate_hz > 0)
    metadata.y_pitch_mm = metadata.scan_speed_mm_s / metadata.profile_rate_hz;
}

void check_metadata(const ScanMetadata& metadata, const std::string& what) {
  const std::array<std::pair<const char*, double>, 5> values = {{{"x_pitch_mm", metadata.x_pitch_mm},
                                                                 {"y_pitch_mm", metadata.y_pitch_mm},
                                                                 {"scan_speed_mm_s", metadata.scan_speed_mm_s},
                                                                 {"profile_rate_hz", metadata.profile_rate_hz},
                                                                 {"point_rate_hz", metadata.point_rate_hz}}};
  for (const auto& [name, value] : values)
    require(std::isfinite(value) && value >= 0,
            what + ": " + name + " is " + format_number(value) + ", must be a finite number >= 0 (0 = unknown)");
  if (metadata.y_pitch_mm > 0 && metadata.scan_speed_mm_s > 0 && metadata.profile_rate_hz > 0) {
    const double from_speed_mm = metadata.scan_speed_mm_s / metadata.profile_rate_hz;
    const double disagreement = std::fabs(from_speed_mm - metadata.y_pitch_mm) / metadata.y_pitch_mm;
    require(disagreement <= kPitchAgreement,
            what + ": y_pitch_mm " + format_number(metadata.y_pitch_mm) + " disagrees with scan_speed_mm_s " +
                format_number(metadata.scan_speed_mm_s) + " / profile_rate_hz " +
                format_number(metadata.profile_rate_hz) + " = " + format_number(from_speed_mm) + " mm by " +
                percent(disagreement) + " (more than " + percent(kPitchAgreement) + ")");
  }
}

void check_dimensions(const Descriptor& descriptor, const Grid& grid, const std::string& label) {
  const bool width_ok = !descriptor.width || *descriptor.width == grid.width;
  const bool height_ok = !descriptor.height || *descriptor.height == grid.height;
  if (width_ok && height_ok) return;
  const auto said = [](const std::optional<std::uint32_t>& v) { return v ? std::to_string(*v) : std::string("any"); };
  throw Error(label + ": descriptor says " + said(descriptor.width) + " x " + said(descriptor.height) +
              " (points per profile x profiles), data has " + std::to_string(grid.width) + " x " +
              std::to_string(grid.height) + " (" + descriptor.data.string() + ")");
}

std::vector<std::uint32_t> find_empty_profiles(const PointCloud& cloud) {
  std::vector<std::uint8_t> has_point(cloud.grid.height, 0);
  for (const std::uint32_t cell : cloud.grid.cell) has_point[cloud.grid.row_of(cell)] = 1;
  std::vector<std::uint32_t> empty;
  for (std::uint32_t row = 0; row < cloud.grid.height; ++row)
    if (!has_point[row]) empty.push_back(row);
  return empty;
}

void check_structure(const ProfileScan& scan, const std::string& what) {
  require(scan.cloud.organized(), what + ": the cloud is not organized (no grid); a profile scan is a grid of "
                                         "profiles (points per profile x profiles)");
  validate(scan.cloud, what);
  check_metadata(scan.metadata, what);
}

ProfileScan finish(PointCloud cloud, ScanMetadata metadata, const std::string& what, const ProfileReadOptions& options) {
  ProfileScan scan;
  scan.cloud = std::move(cloud);
  scan.cloud.frame_id = kFrameId;
  complete_pitch(metadata);
  if (scan.cloud.organized()) {
    // A pcd's points carry their positions; the pitches are only what the grid shows when nothing says.
    if (metadata.x_pitch_mm == 0) metadata.x_pitch_mm = median_spacing_mm(scan.cloud, true);
    if (metadata.y_pitch_mm == 0) metadata.y_pitch_mm = median_spacing_mm(scan.cloud, false);
  }
  scan.metadata = std::move(metadata);
  check_profile_scan(scan, what, options);
  scan.empty_profiles = find_empty_profiles(scan.cloud);
  return scan;
}

PointCloud read_organized_pcd(const std::filesystem::path& path) {
  io::ReadResult read = io::read_pcd(path);
  require(read.cloud.organized(), path.string() + ": not an organized PCD (HEIGHT 1); a profile scan needs its grid "
                                                  "(WIDTH points per profile, HEIGHT profiles)");
  return std::move(read.cloud);
}

ProfileScan read_descriptor(const std::filesystem::path& path, const ProfileReadOptions& options) {
  const std::string label = path.string();
  const Descriptor descriptor = parse_descriptor(path);
  std::error_code error;
  require(std::filesystem::is_regular_file(descriptor.data, error),
          label + ": data: " + descriptor.data.string() + ": no such file");

  ScanMetadata metadata = descriptor.metadata;
  metadata.x_pitch_mm = descriptor.x_pitch_mm.value_or(0);
  metadata.y_pitch_mm = descriptor.y_pitch_mm.value_or(0);
  // Disagreeing pitch and speed / rate is a descriptor error, before any data is read.
  check_metadata(metadata, label);
  complete_pitch(metadata);

  PointCloud cloud;
  if (descriptor.kind == DataKind::pcd) {
    cloud = read_organized_pcd(descriptor.data);
  } else {
    require(metadata.x_pitch_mm > 0, label + ": x_pitch_mm: missing; a height grid (csv/png/tiff) needs the spacing "
                                             "of the points within a profile");
    require(metadata.y_pitch_mm > 0, label + ": y_pitch_mm: missing; a height grid (csv/png/tiff) needs the spacing "
                                             "of the profiles (or scan_speed_mm_s and profile_rate_hz)");
    detail::HeightGrid grid;
    if (descriptor.kind == DataKind::csv) {
      grid = detail::read_csv_grid(descriptor.data);
    } else {
      detail::ImageScale scale;
      scale.z_scale_mm_per_count = *descriptor.z_scale_mm_per_count;
      scale.z_offset_mm = *descriptor.z_offset_mm;
      scale.invalid_count = descriptor.invalid_count.value_or(0);
      grid = detail::read_image_grid(descriptor.data, scale);
    }
    cloud = cloud_from_grid(grid, metadata.x_pitch_mm, metadata.y_pitch_mm, descriptor.x_origin_mm.value_or(0),
                            descriptor.y_origin_mm.value_or(0));
  }
  check_dimensions(descriptor, cloud.grid, label);
  return finish(std::move(cloud), std::move(metadata), label, options);
}

// ---------------------------------------------------------------------------------------------------------
// Writing

struct GridPlacement {
  double x_origin_mm = 0, y_origin_mm = 0;
};

// The cloud as a dense height grid, checking that every point sits on its nominal cell position.
detail::HeightGrid height_grid_of(const ProfileScan& scan, const ScanMetadata& metadata, const std::string& what,
                                  const std::string& encoding, GridPlacement& placement) {
  const PointCloud& cloud = scan.cloud;
  require(metadata.x_pitch_mm > 0 && metadata.y_pitch_mm > 0,
          what + ": a height grid (" + encoding + ") needs metadata.x_pitch_mm and y_pitch_mm (or scan speed and "
                 "profile rate), got " + format_number(metadata.x_pitch_mm) + " and " +
              format_number(metadata.y_pitch_mm) + "; write as pcd instead to keep the points as they are");
  detail::HeightGrid grid;
  grid.width = cloud.grid.width;
  grid.height = cloud.grid.height;
  grid.z_mm.assign(cloud.grid.cell_count(), std::numeric_limits<float>::quiet_NaN());
  if (cloud.empty()) return grid;
  // The origin from the first point: the grid has no other anchor.
  const std::uint32_t first = cloud.grid.cell.front();
  placement.x_origin_mm = double(cloud.points.front().x) - cloud.grid.column_of(first) * metadata.x_pitch_mm;
  placement.y_origin_mm = double(cloud.points.front().y) - cloud.grid.row_of(first) * metadata.y_pitch_mm;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::uint32_t cell = cloud.grid.cell[i];
    const std::uint32_t row = cloud.grid.row_of(cell), column = cloud.grid.column_of(cell);
    const double x_mm = placement.x_origin_mm + column * metadata.x_pitch_mm;
    const double y_mm = placement.y_origin_mm + row * metadata.y_pitch_mm;
    const Point3f& p = cloud.points[i];
    if (std::fabs(p.x - x_mm) > kGridToleranceMm || std::fabs(p.y - y_mm) > kGridToleranceMm)
      throw Error(what + ": cell (row " + std::to_string(row) + ", column " + std::to_string(column) + ") is at x " +
                  format_number(p.x) + ", y " + format_number(p.y) + " mm, a height grid (" + encoding +
                  ") puts it at x " + format_number(x_mm) + ", y " + format_number(y_mm) + " mm (origin from the "
                  "first point, x_pitch_mm " + format_number(metadata.x_pitch_mm) + ", y_pitch_mm " +
                  format_number(metadata.y_pitch_mm) + ", tolerance " + format_number(kGridToleranceMm) +
                  " mm); write as pcd to keep the points as they are");
    grid.z_mm[cell] = p.z;
  }
  return grid;
}

}  // namespace

void check_profile_scan(const ProfileScan& scan, const std::string& what, const ProfileReadOptions& options) {
  require(std::isfinite(options.max_empty_profile_fraction) && options.max_empty_profile_fraction >= 0 &&
              options.max_empty_profile_fraction <= 1,
          what + ": max_empty_profile_fraction is " + format_number(options.max_empty_profile_fraction) +
              ", must be 0 .. 1");
  check_structure(scan, what);
  const std::uint32_t profiles = scan.cloud.grid.height;
  require(!scan.cloud.empty(), what + ": no valid point in any of the " + std::to_string(profiles) + " profiles");
  const std::vector<std::uint32_t> empty = find_empty_profiles(scan.cloud);
  const double fraction = double(empty.size()) / profiles;
  if (fraction > options.max_empty_profile_fraction) {
    std::string rows;
    for (std::size_t i = 0; i < std::min(empty.size(), kRowsNamed); ++i)
      rows += (i ? ", " : "") + std::to_string(empty[i]);
    if (empty.size() > kRowsNamed) rows += ", ...";
    throw Error(what + ": " + std::to_string(empty.size()) + " of " + std::to_string(profiles) +
                " profiles have no valid point, more than the allowed " + percent(options.max_empty_profile_fraction) +
                " (max_empty_profile_fraction); rows " + rows);
  }
}

ProfileScan read_profile_scan(const std::filesystem::path& path, const ProfileReadOptions& options) {
  const std::string label = path.string();
  const std::string extension = extension_of(path);
  if (extension == ".yaml" || extension == ".yml") return read_descriptor(path, options);
  if (extension == ".pcd") return finish(read_organized_pcd(path), {}, label, options);
  if (extension == ".csv" || extension == ".png" || extension == ".tif" || extension == ".tiff")
    throw Error(label + ": a height grid (" + extension.substr(1) + ") cannot be read without its descriptor, which "
                "gives the pitches (and for images the z scale): read a .yaml beside it starting with 'format: " +
                kFormat + "' and 'data: " + path.filename().string() + "', with x_pitch_mm and y_pitch_mm");
  throw Error(label + ": unknown extension '" + path.extension().string() +
              "'; a profile scan is a descriptor (.yaml/.yml) or an organized .pcd");
}

void write_profile_scan(const ProfileScan& scan, const std::filesystem::path& descriptor_path, GridEncoding encoding,
                        const HeightGridScale& scale) {
  const std::string label = descriptor_path.string();
  const std::string descriptor_extension = extension_of(descriptor_path);
  require(descriptor_extension == ".yaml" || descriptor_extension == ".yml",
          label + ": a profile-scan descriptor is written as .yaml or .yml");
  // Read limits (empty profiles) are the reader's policy; the writer only refuses what cannot be a scan.
  check_structure(scan, label);
  ScanMetadata metadata = scan.metadata;
  complete_pitch(metadata);

  const char* data_extension = encoding == GridEncoding::pcd     ? ".pcd"
                               : encoding == GridEncoding::csv   ? ".csv"
                               : encoding == GridEncoding::png16 ? ".png"
                                                                 : ".tiff";
  std::filesystem::path data_path = descriptor_path;
  data_path.replace_extension(data_extension);
  const std::string data_label = data_path.string();

  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format" << YAML::Value << kFormat;
  out << YAML::Key << "data" << YAML::Value << data_path.filename().string();
  out << YAML::Key << "width" << YAML::Value << scan.cloud.grid.width;
  out << YAML::Key << "height" << YAML::Value << scan.cloud.grid.height;
  const auto number = [&](const char* key, double value) {
    out << YAML::Key << key << YAML::Value << exact_number(value);
  };
  if (metadata.x_pitch_mm > 0) number("x_pitch_mm", metadata.x_pitch_mm);
  if (metadata.y_pitch_mm > 0) number("y_pitch_mm", metadata.y_pitch_mm);

  if (encoding == GridEncoding::pcd) {
    require(scan.cloud.grid.height > 1, label + ": a single profile cannot be written as pcd (a PCD with HEIGHT 1 "
                                                "reads back unordered); write it as csv");
    io::write_pcd(scan.cloud, data_path);
  } else {
    const std::string encoding_name = encoding == GridEncoding::csv ? "csv" : data_extension + 1;
    GridPlacement placement;
    const detail::HeightGrid grid = height_grid_of(scan, metadata, label, encoding_name, placement);
    number("x_origin_mm", placement.x_origin_mm);
    number("y_origin_mm", placement.y_origin_mm);
    if (encoding == GridEncoding::csv) {
      io::write_file_atomically(data_path, detail::encode_csv_grid(grid));
    } else {
      require(std::isfinite(scale.z_scale_mm_per_count) && scale.z_scale_mm_per_count > 0,
              label + ": z_scale_mm_per_count is " + format_number(scale.z_scale_mm_per_count) + ", must be > 0");
      require(std::isfinite(scale.z_offset_mm),
              label + ": z_offset_mm is " + format_number(scale.z_offset_mm) + ", must be finite");
      detail::ImageScale image_scale;
      image_scale.z_scale_mm_per_count = scale.z_scale_mm_per_count;
      image_scale.z_offset_mm = scale.z_offset_mm;
      image_scale.invalid_count = 0;
      io::write_file_atomically(data_path, detail::encode_image_grid(grid, image_scale, data_extension, data_label));
      number("z_scale_mm_per_count", scale.z_scale_mm_per_count);
      number("z_offset_mm", scale.z_offset_mm);
      out << YAML::Key << "invalid_count" << YAML::Value << 0;
    }
  }
  if (metadata.scan_speed_mm_s > 0) number("scan_speed_mm_s", metadata.scan_speed_mm_s);
  if (metadata.profile_rate_hz > 0) number("profile_rate_hz", metadata.profile_rate_hz);
  if (metadata.point_rate_hz > 0) number("point_rate_hz", metadata.point_rate_hz);
  if (!metadata.scanner.empty()) out << YAML::Key << "scanner" << YAML::Value << YAML::DoubleQuoted << metadata.scanner;
  out << YAML::EndMap;
  require(out.good(), label + ": cannot write the descriptor: " + out.GetLastError());
  // The descriptor last: whoever sees it finds its data complete.
  io::write_file_atomically(descriptor_path, std::string(out.c_str()) + "\n");
}

}  // namespace deflash::profile
