#pragma once
// Dense Z grids as they are stored in CSV and 16-bit images, before they become a point cloud.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace deflash::profile::detail {

// Row-major: width values per profile, height profiles; NaN = missing cell.
struct HeightGrid {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<float> z_mm;
};

struct ImageScale {
  double z_scale_mm_per_count = 0;
  double z_offset_mm = 0;
  std::uint32_t invalid_count = 0;  // the count that means "no return"
};

// Throw Error naming the file (and the line and column for CSV).
// The whole file as text; Error naming the path when it cannot be read.
std::string read_text(const std::filesystem::path& path);

HeightGrid read_csv_grid(const std::filesystem::path& path);
HeightGrid read_image_grid(const std::filesystem::path& path, const ImageScale& scale);

// The file's bytes: values in their shortest form that reads back as the same float.
std::string encode_csv_grid(const HeightGrid& grid);
// ".png" or ".tiff"; a missing cell becomes count 0, so every present z must map to 1..65535 (Error
// naming the cell, the value and the usable z range; `what` names the file).
std::vector<std::uint8_t> encode_image_grid(const HeightGrid& grid, const ImageScale& scale, const std::string& extension,
                                            const std::string& what);

}  // namespace deflash::profile::detail
