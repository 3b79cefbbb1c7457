#pragma once
// Spatial (Morton, Z-order) ordering of points: nearby points get nearby positions, so that a loop over
// the points in this order revisits the same KD-tree nodes and reference points while they are in cache.
#include <cstdint>
#include <vector>

#include "deflash/core/point_cloud.hpp"

namespace deflash::geometry {

// A permutation of [0, n): the points sorted by their 30-bit Morton code (10 bits per axis over the
// points' bounding box), ties in input order. O(n) (radix sort), deterministic.
std::vector<std::uint32_t> morton_order(const std::vector<Point3f>& points);

// The same over a given grid (origin, cell edge cell_mm): points in the same grid cell end up
// consecutive, cells in Morton order, as long as the points span at most 1024 cells per axis (beyond
// that, groups of 2^b cells take the cells' place). Points below the origin go to cell 0 of that axis.
std::vector<std::uint32_t> morton_order(const std::vector<Point3f>& points, const double origin_mm[3], double cell_mm);

}  // namespace deflash::geometry
