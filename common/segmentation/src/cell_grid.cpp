#include "cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace deflash::segmentation::detail {
namespace {
constexpr std::uint64_t kEmpty = std::numeric_limits<std::uint64_t>::max();
}

CellGrid::CellGrid(const std::vector<Point3f>& points, double cell_mm) : cell_mm_(cell_mm) {
  if (points.empty() || !(cell_mm > 0) || !std::isfinite(cell_mm)) return;
  inverse_cell_ = 1.0 / cell_mm;
  double lo[3] = {points[0].x, points[0].y, points[0].z}, hi[3] = {lo[0], lo[1], lo[2]};
  for (const Point3f& p : points) {
    const double c[3] = {p.x, p.y, p.z};
    for (int a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], c[a]);
      hi[a] = std::max(hi[a], c[a]);
    }
  }
  // Two cells of room below the points, so that block neighbours of every occupied cell have
  // non-negative indices.
  for (int a = 0; a < 3; ++a) {
    origin_[a] = lo[a] - 2 * cell_mm;
    if ((hi[a] - origin_[a]) / cell_mm + 2 >= double(kRange)) return;  // too fine for 20 bits: disabled
  }
  std::vector<std::pair<std::uint64_t, std::uint32_t>> items(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    Cell c;
    cell_of(points[i], c);
    items[i] = {key(c.x, c.y, c.z), static_cast<std::uint32_t>(i)};
  }
  std::sort(items.begin(), items.end());
  x_.resize(points.size());
  y_.resize(points.size());
  z_.resize(points.size());
  indices_.resize(points.size());
  std::size_t cells = 0;
  for (std::size_t i = 0; i < items.size(); ++i) {
    const Point3f& p = points[items[i].second];
    x_[i] = p.x;
    y_[i] = p.y;
    z_[i] = p.z;
    indices_[i] = items[i].second;
    if (i == 0 || items[i].first != items[i - 1].first) ++cells;
  }
  int bits = 4;
  while ((std::size_t(1) << bits) < 2 * cells) ++bits;
  shift_ = 64 - bits;
  table_keys_.assign(std::size_t(1) << bits, kEmpty);
  table_begin_.assign(table_keys_.size(), 0);
  table_end_.assign(table_keys_.size(), 0);
  const std::size_t mask = table_keys_.size() - 1;
  for (std::size_t i = 0; i < items.size();) {
    std::size_t j = i;
    while (j < items.size() && items[j].first == items[i].first) ++j;
    std::size_t s = slot(items[i].first);
    while (table_keys_[s] != kEmpty) s = (s + 1) & mask;
    table_keys_[s] = items[i].first;
    table_begin_[s] = static_cast<std::uint32_t>(i);
    table_end_[s] = static_cast<std::uint32_t>(j);
    i = j;
  }
}

bool CellGrid::cell_of(const Point3f& q, Cell& cell) const {
  const double c[3] = {(q.x - origin_[0]) * inverse_cell_, (q.y - origin_[1]) * inverse_cell_,
                       (q.z - origin_[2]) * inverse_cell_};
  std::int64_t i[3];
  for (int a = 0; a < 3; ++a) {
    if (!(c[a] >= 1 && c[a] < double(kRange - 1))) return false;  // the block must stay in range
    i[a] = static_cast<std::int64_t>(c[a]);
  }
  cell = {i[0], i[1], i[2]};
  return true;
}

double CellGrid::block_clearance(const Point3f& q, const Cell& cell) const {
  const double c[3] = {q.x, q.y, q.z};
  const std::int64_t i[3] = {cell.x, cell.y, cell.z};
  double clearance = std::numeric_limits<double>::max();
  for (int a = 0; a < 3; ++a) {
    const double low = origin_[a] + double(i[a] - 1) * cell_mm_, high = origin_[a] + double(i[a] + 2) * cell_mm_;
    clearance = std::min(clearance, std::min(c[a] - low, high - c[a]));
  }
  return clearance;
}

void CellGrid::gather_block(const Cell& cell, Block& block) const {
  block.clear();
  const std::size_t mask = table_keys_.size() - 1;
  const auto append = [&](const std::vector<float>& from, std::vector<float>& to, std::uint32_t b, std::uint32_t e) {
    to.insert(to.end(), from.begin() + b, from.begin() + e);
  };
  for (std::int64_t dz = -1; dz <= 1; ++dz)
    for (std::int64_t dy = -1; dy <= 1; ++dy)
      for (std::int64_t dx = -1; dx <= 1; ++dx) {
        const std::uint64_t k = key(cell.x + dx, cell.y + dy, cell.z + dz);
        for (std::size_t s = slot(k); table_keys_[s] != kEmpty; s = (s + 1) & mask) {
          if (table_keys_[s] != k) continue;
          const std::uint32_t b = table_begin_[s], e = table_end_[s];
          append(x_, block.x, b, e);
          append(y_, block.y, b, e);
          append(z_, block.z, b, e);
          block.index.insert(block.index.end(), indices_.begin() + b, indices_.begin() + e);
          break;
        }
      }
}

}  // namespace deflash::segmentation::detail
