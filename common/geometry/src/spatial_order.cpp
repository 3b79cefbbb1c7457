#include "deflash/geometry/spatial_order.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "deflash/geometry/parallel.hpp"

namespace deflash::geometry {
namespace {

// Spreads the low 10 bits of v so that two zero bits separate each: ...b2 0 0 b1 0 0 b0.
std::uint32_t spread_bits(std::uint32_t v) {
  v &= 0x3ffu;
  v = (v | (v << 16)) & 0x030000ffu;
  v = (v | (v << 8)) & 0x0300f00fu;
  v = (v | (v << 4)) & 0x030c30c3u;
  v = (v | (v << 2)) & 0x09249249u;
  return v;
}

struct Box {
  float min[3] = {std::numeric_limits<float>::max(), std::numeric_limits<float>::max(),
                  std::numeric_limits<float>::max()};
  float max[3] = {std::numeric_limits<float>::lowest(), std::numeric_limits<float>::lowest(),
                  std::numeric_limits<float>::lowest()};
  void add(const Point3f& p) {
    const float c[3] = {p.x, p.y, p.z};
    for (int a = 0; a < 3; ++a) {
      min[a] = std::min(min[a], c[a]);
      max[a] = std::max(max[a], c[a]);
    }
  }
  void add(const Box& b) {
    for (int a = 0; a < 3; ++a) {
      min[a] = std::min(min[a], b.min[a]);
      max[a] = std::max(max[a], b.max[a]);
    }
  }
};

// In parallel: this runs on every 600k-point scan, where core::bounds' serial loop would show.
Box parallel_bounds(const std::vector<Point3f>& points) {
  return geometry::parallel_reduce<Box>(
      points.size(), Box{},
      [&](std::size_t begin, std::size_t end) {
        Box b;
        for (std::size_t i = begin; i < end; ++i) b.add(points[i]);
        return b;
      },
      [](Box& total, const Box& part) { total.add(part); });
}

// Sorts by the Morton code of the cell index (p - origin) * scale, each axis shifted right by `shift`
// bits and clamped to 10 bits.
std::vector<std::uint32_t> sort_by_cell(const std::vector<Point3f>& points, const double origin[3], double scale, int shift) {
  const std::size_t n = points.size();
  std::vector<std::uint32_t> order(n);
  // Code in the high 32 bits, index in the low: the sort moves one word per point and reads sequentially.
  std::vector<std::uint64_t> items(n);
  geometry::parallel_for(n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Point3f& p = points[i];
      const auto cell = [&](float v, int a) {
        const double c = std::clamp((double(v) - origin[a]) * scale, 0.0, 2147483647.0);
        return std::min<std::uint32_t>(static_cast<std::uint32_t>(c) >> shift, 1023u);
      };
      const std::uint32_t code =
          spread_bits(cell(p.x, 0)) | (spread_bits(cell(p.y, 1)) << 1) | (spread_bits(cell(p.z, 2)) << 2);
      items[i] = (std::uint64_t(code) << 32) | std::uint64_t(i);
    }
  });
  // LSD radix sort on the code, 3 passes of 10 bits; stable, so ties keep input order.
  std::vector<std::uint64_t> scratch(n);
  std::array<std::size_t, 1025> count{};
  for (int pass = 0; pass < 3; ++pass) {
    const int bit = 32 + 10 * pass;
    count.fill(0);
    for (const std::uint64_t item : items) ++count[((item >> bit) & 0x3ffu) + 1];
    for (std::size_t b = 1; b < count.size(); ++b) count[b] += count[b - 1];
    for (const std::uint64_t item : items) scratch[count[(item >> bit) & 0x3ffu]++] = item;
    items.swap(scratch);
  }
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(items[i] & 0xffffffffu);
  return order;
}

}  // namespace

std::vector<std::uint32_t> morton_order(const std::vector<Point3f>& points, const double origin[3], double cell_mm) {
  if (points.empty()) return {};
  const Box box = parallel_bounds(points);
  double cells = 0;
  for (int a = 0; a < 3; ++a) cells = std::max(cells, (double(box.max[a]) - origin[a]) / cell_mm);
  int shift = 0;
  while (shift < 20 && cells >= double(1u << (10 + shift))) ++shift;
  return sort_by_cell(points, origin, 1.0 / cell_mm, shift);
}

std::vector<std::uint32_t> morton_order(const std::vector<Point3f>& points) {
  if (points.empty()) return {};
  const Box box = parallel_bounds(points);
  // One cube over the largest side: cells stay cubic, so the curve's locality is the same along every axis.
  float side = 0;
  for (int a = 0; a < 3; ++a) side = std::max(side, box.max[a] - box.min[a]);
  const double origin[3] = {box.min[0], box.min[1], box.min[2]};
  return sort_by_cell(points, origin, side > 0 ? 1023.0 / double(side) : 0.0, 0);
}

}  // namespace deflash::geometry
