#pragma once
// A uniform grid over the reference points for exact k-nearest-neighbour queries near the surface.
//
// Why not only the KD-tree: on the 2-core target a nanoflann k = 6 search costs ~1.3 us, about twice the
// whole per-point budget of the distance stage (600k points in 200 ms). Queries near the surface — all
// but the flash and the specks — are answered from the 3x3x3 block of cells around them instead, with a
// proof that the answer is exact (the k-th candidate is closer than the block's boundary); the others go
// to the KD-tree. Consecutive queries in Morton order mostly share a cell, so the block's points are
// gathered once for many queries.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "deflash/core/point_cloud.hpp"

namespace deflash::segmentation::detail {

class CellGrid {
 public:
  CellGrid() = default;
  // cell_mm > 0. Points outside a 2^20-cell range per axis are not representable: enabled() is false.
  CellGrid(const std::vector<Point3f>& points, double cell_mm);

  bool enabled() const { return !table_keys_.empty(); }
  double cell_mm() const { return cell_mm_; }
  const double* origin_mm() const { return origin_; }

  struct Cell {
    std::int64_t x = 0, y = 0, z = 0;
    bool operator==(const Cell& o) const { return x == o.x && y == o.y && z == o.z; }
    bool operator!=(const Cell& o) const { return !(*this == o); }
  };
  // The cell of q; false when q lies outside the representable range.
  bool cell_of(const Point3f& q, Cell& cell) const;
  // Distance (mm) from q, inside `cell`, to the boundary of the 3x3x3 block centred on `cell`: every
  // point outside the block is at least this far from q.
  double block_clearance(const Point3f& q, const Cell& cell) const;

  // The points of a 3x3x3 block, coordinates split by axis so that distance loops vectorize.
  struct Block {
    std::vector<float> x, y, z;
    std::vector<std::uint32_t> index;  // original point index
    void clear() {
      x.clear();
      y.clear();
      z.clear();
      index.clear();
    }
    std::size_t size() const { return index.size(); }
  };
  // Replaces `block` by the points of the 3x3x3 block centred on `cell`.
  void gather_block(const Cell& cell, Block& block) const;

 private:
  static constexpr std::int64_t kRange = std::int64_t(1) << 20;
  std::uint64_t key(std::int64_t x, std::int64_t y, std::int64_t z) const {
    return (std::uint64_t(x) << 42) | (std::uint64_t(y) << 21) | std::uint64_t(z);
  }
  std::size_t slot(std::uint64_t key) const { return std::size_t((key * 0x9e3779b97f4a7c15ull) >> shift_); }

  double cell_mm_ = 0;
  double origin_[3] = {0, 0, 0};
  double inverse_cell_ = 0;
  std::vector<float> x_, y_, z_;         // the points, sorted by cell
  std::vector<std::uint32_t> indices_;   // original index of each
  // Open addressing, linear probing: cell key -> [begin, end) in points_.
  std::vector<std::uint64_t> table_keys_;
  std::vector<std::uint32_t> table_begin_, table_end_;
  int shift_ = 64;
};

}  // namespace deflash::segmentation::detail
