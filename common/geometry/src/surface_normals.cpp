#include "deflash/geometry/surface_normals.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/geometry/spatial_order.hpp"
#include "orientation.hpp"

namespace deflash::geometry {

namespace detail {

// How far the link (a, b) can be trusted to carry the orientation, signed: > 0 when the two normals are
// consistently oriented. n_a . n_b alone is about 0 across a 90-degree edge and says nothing there; the
// second term is what the chord between the points says: for consistent outward (or inward) normals the
// chord leaves one point's tangent plane on the side opposite to where it enters the other's, on convex
// and concave edges alike. On a circle both terms add up to (1 + cos angle) / 2; only a fold (the two
// sides of a wall thinner than the link) leaves it near 0.
float link_consistency(const Eigen::Vector3f& pa, const Eigen::Vector3f& na, const Eigen::Vector3f& pb,
                       const Eigen::Vector3f& nb) {
  Eigen::Vector3f chord = pb - pa;
  const float length = chord.norm();
  if (!(length > 0)) return na.dot(nb);
  chord /= length;
  return na.dot(nb) - chord.dot(na) * chord.dot(nb);
}

std::size_t orient_over_graph(std::vector<Point3f>& normals, const std::vector<Point3f>& points,
                              const std::vector<std::uint32_t>& neighbours, const std::vector<std::uint8_t>& count,
                              std::size_t degree) {
  const std::size_t n = points.size();
  // Prim's maximum spanning tree on |consistency|: the sign travels along the surest links first, so it
  // crosses folds (where a wrong flip is likely) last. The weights lie in [0, 1]: a bucket queue (LIFO
  // within a bucket, so still deterministic) instead of a heap makes it linear in the links.
  constexpr int kBuckets = 256;
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> bucket(kBuckets);  // (from, to)
  std::vector<std::uint8_t> visited(n, 0);
  std::vector<std::uint32_t> piece(n, 0);
  std::uint32_t pieces = 0;
  for (std::uint32_t seed = 0; seed < n; ++seed) {
    if (visited[seed]) continue;
    const std::uint32_t id = pieces++;
    int top = -1;  // highest bucket that may be non-empty
    auto push_links = [&](std::uint32_t from) {
      const Eigen::Vector3f pf = to_eigenf(points[from]), nf = to_eigenf(normals[from]);
      for (std::size_t j = 0; j < count[from]; ++j) {
        const std::uint32_t to = neighbours[from * degree + j];
        if (visited[to]) continue;
        const float w = std::abs(link_consistency(pf, nf, to_eigenf(points[to]), to_eigenf(normals[to])));
        const int b = std::min(kBuckets - 1, static_cast<int>(w * kBuckets));
        bucket[static_cast<std::size_t>(b)].push_back({from, to});
        top = std::max(top, b);
      }
    };
    visited[seed] = 1;
    piece[seed] = id;
    push_links(seed);
    while (top >= 0) {
      auto& queue = bucket[static_cast<std::size_t>(top)];
      if (queue.empty()) {
        --top;
        continue;
      }
      const auto [from, to] = queue.back();
      queue.pop_back();
      if (visited[to]) continue;
      visited[to] = 1;
      piece[to] = id;
      if (link_consistency(to_eigenf(points[from]), to_eigenf(normals[from]), to_eigenf(points[to]),
                           to_eigenf(normals[to])) < 0)
        normals[to] = Point3f{-normals[to].x, -normals[to].y, -normals[to].z};
      push_links(to);
    }
  }
  // Each piece outward: most of its normals point away from its centroid (true on a closed part).
  std::vector<Eigen::Vector3d> centroid(pieces, Eigen::Vector3d::Zero());
  std::vector<std::size_t> members(pieces, 0);
  for (std::size_t i = 0; i < n; ++i) {
    centroid[piece[i]] += to_eigen(points[i]);
    ++members[piece[i]];
  }
  for (std::uint32_t c = 0; c < pieces; ++c) centroid[c] /= double(members[c]);
  std::vector<long long> outward_votes(pieces, 0);
  for (std::size_t i = 0; i < n; ++i)
    outward_votes[piece[i]] += to_eigen(normals[i]).dot(to_eigen(points[i]) - centroid[piece[i]]) >= 0 ? 1 : -1;
  for (std::size_t i = 0; i < n; ++i)
    if (outward_votes[piece[i]] < 0) normals[i] = Point3f{-normals[i].x, -normals[i].y, -normals[i].z};
  return pieces;
}

}  // namespace detail

SurfaceNormals estimate_surface_normals(const std::vector<Point3f>& points, const KdTree& tree,
                                        const SurfaceNormalOptions& o) {
  require(o.plane_neighbours >= 3 && o.plane_neighbours <= 32,
          "surface normals: plane_neighbours must be in [3, 32], is " + std::to_string(o.plane_neighbours));
  require(o.orientation_neighbours >= 1 && o.orientation_neighbours < o.plane_neighbours,
          "surface normals: orientation_neighbours must be in [1, plane_neighbours - 1], is " +
              std::to_string(o.orientation_neighbours));
  require(o.flatter_factor >= 1, "surface normals: flatter_factor must be >= 1");
  require(o.plane_pass_fraction >= 0, "surface normals: plane_pass_fraction must be >= 0");
  require(tree.size() == points.size(), "surface normals: the tree must hold exactly the points");
  const std::size_t n = points.size();
  require(n >= o.plane_neighbours, "surface normals: " + std::to_string(n) + " points, need at least " +
                                       std::to_string(o.plane_neighbours));

  // Neighbours (the point itself first), each point's own plane and its flatness.
  const std::size_t k = o.plane_neighbours;
  std::vector<std::uint32_t> neighbours(n * k);
  std::vector<Eigen::Vector3f> normal(n), centre(n);
  std::vector<float> residual(n), radius(n);  // mean squared distance to the plane (mm^2); neighbourhood radius (mm)
  // Queries in Morton order revisit the same tree nodes while they are in cache: several times faster
  // than the file's (often random) order, with the same results.
  const std::vector<std::uint32_t> order = morton_order(points);
  parallel_for(n, [&](std::size_t begin, std::size_t end) {
    std::vector<Neighbour> found(k);
    for (std::size_t position = begin; position < end; ++position) {
      const std::size_t i = order[position];
      const std::size_t m = tree.k_nearest(points[i], k, found.data());
      // Coincident points may come in any order: put the point itself first, the rest by (distance, index).
      std::sort(found.begin(), found.begin() + static_cast<std::ptrdiff_t>(m), [&](const Neighbour& a, const Neighbour& b) {
        if ((a.index == i) != (b.index == i)) return a.index == i;
        return a.squared_distance_mm2 < b.squared_distance_mm2 ||
               (a.squared_distance_mm2 == b.squared_distance_mm2 && a.index < b.index);
      });
      for (std::size_t j = 0; j < k; ++j) neighbours[i * k + j] = found[std::min(j, m - 1)].index;
      const Eigen::Vector3d origin = to_eigen(points[i]);
      Eigen::Vector3d sum = Eigen::Vector3d::Zero();
      Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
      const std::size_t kp = m;
      for (std::size_t j = 0; j < kp; ++j) {
        const Eigen::Vector3d d = to_eigen(points[found[j].index]) - origin;
        sum += d;
        sum_sq.noalias() += d * d.transpose();
      }
      const Eigen::Vector3d mean = sum / double(kp);
      const Eigen::Matrix3d covariance = sum_sq / double(kp) - mean * mean.transpose();
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
      solver.computeDirect(covariance);
      Eigen::Vector3d nn = solver.eigenvectors().col(0);
      if (!nn.allFinite() || nn.norm() < 0.5) nn = Eigen::Vector3d::UnitZ();
      normal[i] = nn.normalized().cast<float>();
      centre[i] = (origin + mean).cast<float>();
      residual[i] = static_cast<float>(std::max(0.0, solver.eigenvalues()(0)));
      radius[i] = std::sqrt(found[kp - 1].squared_distance_mm2);
    }
  });

  // Shifted neighbourhoods: the flattest candidate plane that passes through the point. The candidates are
  // the neighbours' neighbours (twice the neighbourhood radius, without a second, wider search): a point
  // on an edge reaches planes that lie wholly on either face.
  SurfaceNormals out;
  out.normals.resize(n);
  std::vector<std::uint8_t> shifted(n, 0);
  const float factor = static_cast<float>(o.flatter_factor), pass = static_cast<float>(o.plane_pass_fraction);
  // Most points lie on a face or a smooth patch, as flat as the surface gets: their own plane is the one
  // to keep, and the search (144 candidates each) is spent only on the rest. "As flat as it gets" is twice
  // the median residual (the noise and curvature floor of this cloud).
  std::vector<float> sorted_residual = residual;
  const auto middle = sorted_residual.begin() + static_cast<std::ptrdiff_t>(n / 2);
  std::nth_element(sorted_residual.begin(), middle, sorted_residual.end());
  const float flat = 2 * *middle;
  parallel_for(n, [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Eigen::Vector3f p = to_eigenf(points[i]);
      std::size_t best = i;
      float best_residual = residual[i];
      if (best_residual <= flat) {
        out.normals[i] = Point3f{normal[i].x(), normal[i].y(), normal[i].z()};
        continue;
      }
      for (std::size_t a = 0; a < k; ++a) {
        const std::uint32_t via = neighbours[i * k + a];
        for (std::size_t b = 0; b < k; ++b) {
          const std::uint32_t c = neighbours[std::size_t(via) * k + b];
          // Strictly flatter (ties keep the earlier one): the choice does not depend on the visiting order
          // beyond the fixed neighbour order.
          if (!(residual[c] * factor < best_residual)) continue;
          const float tolerance = std::max(3 * std::sqrt(residual[c]), pass * radius[c]);
          if (std::abs(normal[c].dot(p - centre[c])) > tolerance) continue;
          best = c;
          best_residual = residual[c];
        }
      }
      const Eigen::Vector3f& chosen = normal[best];
      out.normals[i] = Point3f{chosen.x(), chosen.y(), chosen.z()};
      shifted[i] = best != i ? 1 : 0;
    }
  });
  for (std::uint8_t s : shifted) out.shifted_points += s;

  // Orientation over the nearest links (the point itself, first in each row, left out).
  const std::size_t degree = o.orientation_neighbours;
  std::vector<std::uint32_t> links(n * degree);
  std::vector<std::uint8_t> link_count(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t c = 0;
    for (std::size_t j = 1; j < k && c < degree; ++j)
      if (neighbours[i * k + j] != i) links[i * degree + c++] = neighbours[i * k + j];
    link_count[i] = static_cast<std::uint8_t>(c);
  }
  out.pieces = detail::orient_over_graph(out.normals, points, links, link_count, degree);
  return out;
}

}  // namespace deflash::geometry
