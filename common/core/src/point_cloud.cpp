#include "deflash/core/point_cloud.hpp"

#include <algorithm>
#include <cmath>

#include "deflash/core/error.hpp"

namespace deflash {

const PointAttribute* PointCloud::find_attribute(const std::string& name) const {
  for (const auto& attribute : attributes)
    if (attribute.name == name) return &attribute;
  return nullptr;
}

PointAttribute* PointCloud::find_attribute(const std::string& name) {
  for (auto& attribute : attributes)
    if (attribute.name == name) return &attribute;
  return nullptr;
}

std::vector<std::int32_t> point_index_by_cell(const PointCloud& cloud) {
  std::vector<std::int32_t> point_at(cloud.grid.cell_count(), kNoPoint);
  for (std::size_t i = 0; i < cloud.grid.cell.size(); ++i) point_at[cloud.grid.cell[i]] = static_cast<std::int32_t>(i);
  return point_at;
}

Bounds3f bounds(const PointCloud& cloud) { return bounds(cloud.points); }

Bounds3f bounds(const std::vector<Point3f>& points) {
  require(!points.empty(), "bounds of an empty point cloud");
  Bounds3f b{points.front(), points.front()};
  for (const auto& p : points) {
    b.min = {std::min(b.min.x, p.x), std::min(b.min.y, p.y), std::min(b.min.z, p.z)};
    b.max = {std::max(b.max.x, p.x), std::max(b.max.y, p.y), std::max(b.max.z, p.z)};
  }
  return b;
}

double diagonal_mm(const Bounds3f& b) {
  const double dx = double(b.max.x) - b.min.x, dy = double(b.max.y) - b.min.y, dz = double(b.max.z) - b.min.z;
  return std::sqrt(dx * dx + dy * dy + dz * dz);
}

float max_extent(const Bounds3f& b) {
  return std::max({b.max.x - b.min.x, b.max.y - b.min.y, b.max.z - b.min.z});
}

void validate(const PointCloud& cloud, const std::string& what) {
  // Checked first, worded only on failure: this runs on every cloud the readers and the codec touch.
  for (std::size_t i = 0; i < cloud.points.size(); ++i) {
    const auto& p = cloud.points[i];
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)))
      throw Error(what + ": point " + std::to_string(i) + " is not finite");
  }
  for (const auto& attribute : cloud.attributes) {
    require(!attribute.name.empty(), what + ": an attribute has no name");
    if (attribute.values.size() != cloud.points.size())
      throw Error(what + ": attribute '" + attribute.name + "' has " + std::to_string(attribute.values.size()) +
                  " values for " + std::to_string(cloud.points.size()) + " points");
  }
  const Grid& grid = cloud.grid;
  if (grid.empty()) {
    if (!grid.cell.empty()) throw Error(what + ": grid cells given without grid dimensions");
    return;
  }
  if (grid.cell.size() != cloud.points.size())
    throw Error(what + ": grid has " + std::to_string(grid.cell.size()) + " cell indices for " +
                std::to_string(cloud.points.size()) + " points");
  for (std::size_t i = 0; i < grid.cell.size(); ++i) {
    if (grid.cell[i] >= grid.cell_count())
      throw Error(what + ": grid cell " + std::to_string(grid.cell[i]) + " of point " + std::to_string(i) +
                  " is outside the " + std::to_string(grid.width) + "x" + std::to_string(grid.height) + " grid");
    if (i > 0 && grid.cell[i] <= grid.cell[i - 1])
      throw Error(what + ": grid cells are not strictly increasing at point " + std::to_string(i));
  }
}

PointDeviation ordered_deviation(const PointCloud& expected, const PointCloud& actual) {
  require(expected.size() == actual.size(), "clouds differ in size: " + std::to_string(expected.size()) +
                                                " points expected, " + std::to_string(actual.size()) + " found");
  require(expected.grid.width == actual.grid.width && expected.grid.height == actual.grid.height &&
              expected.grid.cell == actual.grid.cell,
          "clouds differ in their grid (organization)");
  PointDeviation deviation;
  double sum_squares = 0;
  for (std::size_t i = 0; i < expected.size(); ++i) {
    const Point3f& e = expected.points[i];
    const Point3f& a = actual.points[i];
    const double dx = double(a.x) - e.x, dy = double(a.y) - e.y, dz = double(a.z) - e.z;
    const double squared = dx * dx + dy * dy + dz * dz;
    sum_squares += squared;
    if (squared > deviation.max_mm * deviation.max_mm) {
      deviation.max_mm = std::sqrt(squared);
      deviation.worst_index = i;
    }
  }
  if (!expected.empty()) deviation.rms_mm = std::sqrt(sum_squares / double(expected.size()));
  return deviation;
}

}  // namespace deflash
