#pragma once
// A static KD-tree over 3D points (mm) for nearest-neighbour, k-nearest and radius queries.
//
// Built once from a copy of the points; queries are const and safe from many threads at once.
// Distances come back squared (mm^2), as the search computes them; take the root only where needed.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "deflash/core/point_cloud.hpp"

namespace deflash::geometry {

struct Neighbour {
  std::uint32_t index = 0;   // into the points the tree was built from
  float squared_distance_mm2 = 0;
};

class KdTree {
 public:
  // Throws Error for an empty set or more than 2^32 - 1 points.
  explicit KdTree(std::vector<Point3f> points);
  ~KdTree();
  KdTree(KdTree&&) noexcept;
  KdTree& operator=(KdTree&&) noexcept;
  KdTree(const KdTree&) = delete;
  KdTree& operator=(const KdTree&) = delete;

  std::size_t size() const;
  const std::vector<Point3f>& points() const;

  Neighbour nearest(const Point3f& query) const;

  // The min(k, size()) nearest points, closest first, written to out[0..n); returns n.
  std::size_t k_nearest(const Point3f& query, std::size_t k, Neighbour* out) const;
  std::vector<Neighbour> k_nearest(const Point3f& query, std::size_t k) const;

  // Every point within radius_mm, closest first; `out` is cleared first (pass the same vector to reuse it).
  void within_radius(const Point3f& query, float radius_mm, std::vector<Neighbour>& out) const;

 private:
  struct Index;
  std::unique_ptr<Index> index_;
};

}  // namespace deflash::geometry
