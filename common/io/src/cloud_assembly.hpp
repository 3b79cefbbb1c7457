#pragma once
// Collects the points a reader decodes into a PointCloud, leaving out non-finite ones.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "deflash/core/point_cloud.hpp"

namespace deflash::io::detail {

class CloudAssembly {
 public:
  static constexpr std::uint32_t dropped = std::numeric_limits<std::uint32_t>::max();

  // attribute_names/units give the cloud's attributes in the order add() takes their values.
  // organized: each kept point records its source index as its grid cell.
  // track_source_indices: keeps source index -> point index for remapping faces.
  CloudAssembly(const std::vector<std::string>& attribute_names, const std::vector<std::string>& attribute_units,
                bool organized, bool track_source_indices)
      : organized_(organized), tracking_(track_source_indices) {
    for (std::size_t i = 0; i < attribute_names.size(); ++i)
      cloud_.attributes.push_back({attribute_names[i], attribute_units[i], {}});
  }

  void reserve(std::size_t points) {
    cloud_.points.reserve(points);
    for (auto& attribute : cloud_.attributes) attribute.values.reserve(points);
    if (organized_) cloud_.grid.cell.reserve(points);
    if (tracking_) point_of_source_.reserve(points);
  }

  void add(float x, float y, float z, const float* attribute_values, std::uint32_t source_index) {
    if (!(std::isfinite(x) && std::isfinite(y) && std::isfinite(z))) {
      ++non_finite_dropped_;
      if (tracking_) point_of_source_.push_back(dropped);
      return;
    }
    if (tracking_) point_of_source_.push_back(static_cast<std::uint32_t>(cloud_.points.size()));
    if (organized_) cloud_.grid.cell.push_back(source_index);
    cloud_.points.push_back({x, y, z});
    for (std::size_t i = 0; i < cloud_.attributes.size(); ++i)
      cloud_.attributes[i].values.push_back(attribute_values[i]);
  }

  // Bulk path, for binary data whose point count was checked against the file size: columns are
  // decoded straight into bulk_points() / bulk_attribute(k), and bulk_finish() then squeezes out the
  // non-finite points in one pass. Source index i is the i-th bulk point.
  void bulk_begin(std::size_t points) {
    cloud_.points.resize(points);
    for (auto& attribute : cloud_.attributes) attribute.values.resize(points);
  }
  std::vector<Point3f>& bulk_points() { return cloud_.points; }
  std::vector<float>& bulk_attribute(std::size_t k) { return cloud_.attributes[k].values; }

  void bulk_finish() {
    const std::size_t total = cloud_.points.size();
    if (organized_) cloud_.grid.cell.reserve(total);
    if (tracking_) point_of_source_.reserve(total);
    std::size_t kept = 0;
    for (std::size_t i = 0; i < total; ++i) {
      const Point3f p = cloud_.points[i];
      if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z))) {
        ++non_finite_dropped_;
        if (tracking_) point_of_source_.push_back(dropped);
        continue;
      }
      if (tracking_) point_of_source_.push_back(static_cast<std::uint32_t>(kept));
      if (organized_) cloud_.grid.cell.push_back(static_cast<std::uint32_t>(i));
      if (kept != i) {
        cloud_.points[kept] = p;
        for (auto& attribute : cloud_.attributes) attribute.values[kept] = attribute.values[i];
      }
      ++kept;
    }
    cloud_.points.resize(kept);
    for (auto& attribute : cloud_.attributes) attribute.values.resize(kept);
  }

  PointCloud& cloud() { return cloud_; }
  std::size_t non_finite_dropped() const { return non_finite_dropped_; }
  // Point index of each source index added so far, or `dropped`.
  const std::vector<std::uint32_t>& point_of_source() const { return point_of_source_; }

 private:
  PointCloud cloud_;
  bool organized_;
  bool tracking_;
  std::size_t non_finite_dropped_ = 0;
  std::vector<std::uint32_t> point_of_source_;
};

// A plain word usable as a PLY property or PCD field name, not clashing with the coordinates.
void check_attributes_writable(const PointCloud& cloud, const std::string& label, const char* format_name,
                               const std::vector<std::string>& reserved_names);

}  // namespace deflash::io::detail
