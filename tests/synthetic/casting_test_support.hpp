#pragma once
// Helpers for the casting tests: small option sets and a brute-force point-to-mesh distance.
#include <algorithm>
#include <cstdint>
#include <limits>

#include <Eigen/Core>

#include "deflash/geometry/geometry.hpp"
#include "deflash/synthetic/casting.hpp"

namespace deflash::synthetic::test {

inline CastingOptions small_options(std::uint32_t seed, std::size_t scan_points, std::size_t reference_points) {
  CastingOptions options;
  options.seed = seed;
  options.scan_points = scan_points;
  options.reference_points = reference_points;
  return options;
}

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
inline Eigen::Vector3d closest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                           const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denominator = 1 / (va + vb + vc);
  return a + ab * (vb * denominator) + ac * (vc * denominator);
}

inline double mesh_distance(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::max();
  for (const TriangleIndices& t : mesh.triangles) {
    const Eigen::Vector3d a = geometry::to_eigen(mesh.vertices[t[0]]);
    const Eigen::Vector3d b = geometry::to_eigen(mesh.vertices[t[1]]);
    const Eigen::Vector3d c = geometry::to_eigen(mesh.vertices[t[2]]);
    // Cheap rejection: the triangle's bounding sphere around a.
    const double reach = std::max((b - a).norm(), (c - a).norm());
    const double far = (p - a).norm() - reach;
    if (far > 0 && far * far >= best) continue;
    best = std::min(best, (closest_on_triangle(p, a, b, c) - p).squaredNorm());
  }
  return std::sqrt(best);
}

}  // namespace deflash::synthetic::test
