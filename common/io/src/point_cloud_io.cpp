#include "deflash/io/point_cloud_io.hpp"

#include <algorithm>

#include "cloud_assembly.hpp"
#include "deflash/core/error.hpp"
#include "deflash/io/file_format.hpp"
#include "file_access.hpp"

namespace deflash::io {
namespace {

bool is_plain_word(const std::string& text) {
  return !text.empty() && std::all_of(text.begin(), text.end(), [](char c) { return c > ' ' && c < 0x7f; });
}

}  // namespace

namespace detail {

void check_attributes_writable(const PointCloud& cloud, const std::string& label, const char* format_name,
                               const std::vector<std::string>& reserved_names) {
  validate(cloud, label);
  for (std::size_t i = 0; i < cloud.attributes.size(); ++i) {
    const PointAttribute& attribute = cloud.attributes[i];
    const std::string cannot = label + ": cannot write attribute '" + attribute.name + "' to " + format_name + ": ";
    require(is_plain_word(attribute.name), cannot + "a name must be one word of printable ASCII characters");
    require(attribute.name != "x" && attribute.name != "y" && attribute.name != "z",
            cannot + "the name is taken by a coordinate");
    require(std::find(reserved_names.begin(), reserved_names.end(), attribute.name) == reserved_names.end(),
            cannot + "readers take that name for something else");
    for (std::size_t j = 0; j < i; ++j)
      require(cloud.attributes[j].name != attribute.name, cannot + "another attribute has the same name");
    // The unit travels in a header comment: one line, and surrounding blanks would not survive.
    const std::string& unit = attribute.unit;
    require(std::all_of(unit.begin(), unit.end(), [](char c) { return c >= ' ' && c < 0x7f; }) &&
                (unit.empty() || (unit.front() != ' ' && unit.back() != ' ')),
            cannot + "its unit '" + unit + "' must be printable ASCII without leading or trailing blanks");
  }
}

}  // namespace detail

ReadResult read_point_cloud(const std::filesystem::path& path) {
  return point_cloud_format(path) == FileFormat::Ply ? read_ply(path) : read_pcd(path);
}

void write_point_cloud(const PointCloud& cloud, const std::filesystem::path& path) {
  if (point_cloud_format(path) == FileFormat::Ply)
    write_ply(cloud, path);
  else
    write_pcd(cloud, path);
}

}  // namespace deflash::io
