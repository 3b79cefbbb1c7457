#pragma once
// The point cloud value type every deflash library exchanges.
//
// Units: positions are millimetres in the frame named by frame_id. Every point is finite: readers drop
// NaN/Inf points (and count them) before a cloud is built, so no algorithm ever meets one.
//
// Organized clouds (laser-profile grids, structured-light images) keep their grid: grid_width x
// grid.height cells, and grid.cell[i] is the row-major cell (row * grid.width + column) of points[i].
// Missing cells (no return, dropped NaN) simply have no point. An unordered cloud has an empty grid.
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace deflash {

struct Point3f {
  float x = 0, y = 0, z = 0;
};

inline bool operator==(const Point3f& a, const Point3f& b) { return a.x == b.x && a.y == b.y && a.z == b.z; }

// One float per point, e.g. a flash height in mm or a sensor intensity.
struct PointAttribute {
  std::string name;        // e.g. "height", "intensity"
  std::string unit;        // e.g. "mm"; empty for unitless values
  std::vector<float> values;
};

struct Grid {
  std::uint32_t width = 0;             // cells per row (points per laser profile)
  std::uint32_t height = 0;            // rows (profiles)
  std::vector<std::uint32_t> cell;     // row-major cell index of each point, strictly increasing

  bool empty() const { return width == 0 || height == 0; }
  std::size_t cell_count() const { return std::size_t(width) * height; }
  // A cell's row and column, and the cell of a row and column (row-major).
  std::uint32_t row_of(std::size_t cell_index) const { return static_cast<std::uint32_t>(cell_index / width); }
  std::uint32_t column_of(std::size_t cell_index) const { return static_cast<std::uint32_t>(cell_index % width); }
  std::size_t cell_at(std::size_t row, std::size_t column) const { return row * width + column; }
};

// What point_index_by_cell gives a cell without a point.
constexpr std::int32_t kNoPoint = -1;

struct Bounds3f {
  Point3f min, max;
};

struct PointCloud {
  std::string frame_id;                 // e.g. "scan", "reference"
  std::vector<Point3f> points;          // mm, in frame_id
  std::vector<PointAttribute> attributes;
  Grid grid;                            // empty unless organized

  std::size_t size() const { return points.size(); }
  bool empty() const { return points.empty(); }
  bool organized() const { return !grid.empty(); }

  const PointAttribute* find_attribute(const std::string& name) const;
  PointAttribute* find_attribute(const std::string& name);
};

// Per cell of an organized cloud's grid, the index of its point or kNoPoint (size grid.cell_count()).
std::vector<std::int32_t> point_index_by_cell(const PointCloud& cloud);

// Axis-aligned bounds of the points; throws Error for an empty cloud.
Bounds3f bounds(const PointCloud& cloud);
Bounds3f bounds(const std::vector<Point3f>& points);

// Largest side of the axis-aligned bounds, mm; 0 for fewer than two distinct points.
float max_extent(const Bounds3f& bounds);
// Length of the bounds' diagonal, mm (computed in double).
double diagonal_mm(const Bounds3f& bounds);

// Checks the invariants above (attribute sizes, grid indices in range and increasing, finite points) and
// throws Error naming the first broken one. `what` names the cloud in the message (e.g. a file name).
void validate(const PointCloud& cloud, const std::string& what);

// How far the points of `actual` lie from those of `expected`, point by point in order (a cloud after a
// lossy round trip against its original). Throws Error when the clouds differ in size or grid.
struct PointDeviation {
  double max_mm = 0;          // largest 3D distance
  double rms_mm = 0;
  std::size_t worst_index = 0;
};
PointDeviation ordered_deviation(const PointCloud& expected, const PointCloud& actual);

}  // namespace deflash
