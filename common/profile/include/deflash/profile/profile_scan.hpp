#pragma once
// Laser-profile scans: an organized grid of Z values taken profile by profile, and what the scanner says
// about how it was taken.
//
// A scan on disk is either an organized .pcd (HEIGHT > 1) or a descriptor (.yaml/.yml) naming its data file:
//
//   format: deflash.profile-scan/1   # required, exactly this
//   data: part_0042.csv               # required, relative to the descriptor: .pcd (organized), .csv,
//                                     #   .png (16-bit), .tif/.tiff (16-bit)
//   width: 1200                       # optional, points per profile; checked against the data
//   height: 400                       # optional, profiles; checked against the data
//   x_pitch_mm: 0.05                  # between points of one profile; required for csv/png/tiff,
//   y_pitch_mm: 0.1                   #   for pcd optional (median neighbour spacing along rows/columns)
//   x_origin_mm: 0                    # csv/png/tiff: position of cell (0, 0); default 0
//   y_origin_mm: 0
//   z_scale_mm_per_count: 0.001       # png/tiff: z = count * scale + offset; both required
//   z_offset_mm: -20
//   invalid_count: 0                  # png/tiff: the count that means "no return"; default 0
//   scan_speed_mm_s: 100              # optional; y_pitch = speed / profile rate when y_pitch is missing,
//   profile_rate_hz: 1000             #   and all three must agree within 1 % when all are given
//   point_rate_hz: 1200000            # optional
//   scanner: "LJ-X8080 #123"          # optional, free text
//
// Unknown keys are an Error (a typo must not pass silently).
//
// CSV: one line per profile, Z in mm separated by ',', ';' or tab (one separator per file: ';' if the first
// profile has one, else tab if it has one, else ','; so a decimal comma fails instead of splitting values);
// an empty field, "nan" or "NaN" is a missing cell; lines starting with '#' and blank lines are ignored;
// every profile has the same number of values.
// Images (read with OpenCV, unchanged): 16-bit single channel; a count equal to invalid_count is missing.
//
// Grid layout: row = profile (y), column = point within the profile (x); a csv/png/tiff cell (row, column)
// is the point (x_origin + column * x_pitch, y_origin + row * y_pitch, z).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "deflash/core/point_cloud.hpp"

namespace deflash::profile {

// What the scanner tells about how the grid was taken; 0 / empty = unknown.
struct ScanMetadata {
  double x_pitch_mm = 0;        // between points of one profile (columns)
  double y_pitch_mm = 0;        // between profiles (rows) = scan speed / profile rate
  double scan_speed_mm_s = 0;
  double profile_rate_hz = 0;   // profiles per second
  double point_rate_hz = 0;     // sampling rate of the scanner, points per second
  std::string scanner;          // model / serial, free text
};

struct ProfileScan {
  PointCloud cloud;       // organized: grid.width points per profile, grid.height profiles, frame_id "scan"
  ScanMetadata metadata;
  std::vector<std::uint32_t> empty_profiles;  // rows with no valid point, increasing
};

struct ProfileReadOptions {
  double max_empty_profile_fraction = 0.5;   // more empty profiles than this is an Error
};

// path: a descriptor (.yaml/.yml, format deflash.profile-scan/1, names its data file) or an organized .pcd
// directly. A .csv/.png/.tif given directly is an Error: a height grid needs its descriptor (pitches).
// Throws Error naming the file and the problem.
ProfileScan read_profile_scan(const std::filesystem::path& path, const ProfileReadOptions& options = {});

enum class GridEncoding { pcd, csv, png16, tiff16 };

struct HeightGridScale {  // png16/tiff16 only: z = count * scale + offset, count 0 = missing
  double z_scale_mm_per_count = 0.001;
  double z_offset_mm = 0;
};

// Writes descriptor_path (YAML) and beside it the data file (same stem, extension from the encoding),
// each atomically (temp file beside it, then rename).
// csv/png16/tiff16 need a height grid: point (row, column) at x = x_origin + column*x_pitch, y = y_origin + row*y_pitch
// (within 1e-3 mm, else Error naming the first offending cell; the origin is taken from the first point);
// pcd takes any organized cloud of more than one profile. The scan is checked like check_profile_scan,
// except for the empty-profile limits, which are the reader's policy.
// png16/tiff16: count = round((z - offset) / scale) must lie in 1..65535, else Error naming the value and
// the usable z range.
void write_profile_scan(const ProfileScan& scan, const std::filesystem::path& descriptor_path,
                        GridEncoding encoding = GridEncoding::pcd, const HeightGridScale& scale = {});

// The checks read_profile_scan applies (organized, empty profiles, metadata values); `what` names the scan in messages.
// The empty profiles are found from the cloud; scan.empty_profiles is not consulted.
void check_profile_scan(const ProfileScan& scan, const std::string& what, const ProfileReadOptions& options = {});

}  // namespace deflash::profile
