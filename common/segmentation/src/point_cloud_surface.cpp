#include "deflash/segmentation/point_cloud_surface.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include <Eigen/Eigenvalues>

#include "deflash/core/error.hpp"
#include "deflash/geometry/geometry.hpp"
#include "deflash/geometry/parallel.hpp"
#include "cell_grid.hpp"
#include "deflash/geometry/spatial_order.hpp"

namespace deflash::segmentation {
namespace {

using geometry::Neighbour;

// Orders neighbours by distance, ties by index: the same set always comes out in the same order,
// whichever search produced it.
bool closer(const Neighbour& a, const Neighbour& b) {
  return a.squared_distance_mm2 < b.squared_distance_mm2 ||
         (a.squared_distance_mm2 == b.squared_distance_mm2 && a.index < b.index);
}

// The least-squares plane of points[indices[0..count)]: the same moments as geometry::fit_plane (centred on
// the first point), but only the one eigenvector the plane needs: eigenvalues in closed form, then the
// kernel of (C - lambda_min I) as the longest cross product of its rows. About three times cheaper than
// the full eigen-decomposition, which matters at 600k planes per scan. Falls back to geometry::fit_plane
// when the points are (nearly) collinear and the kernel is not one direction.
geometry::Plane least_squares_plane(const std::vector<Point3f>& points, const std::uint32_t* indices, std::size_t count) {
  const Eigen::Vector3d origin = geometry::to_eigen(points[indices[0]]);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d d = geometry::to_eigen(points[indices[i]]) - origin;
    sum += d;
    sum_sq.noalias() += d * d.transpose();
  }
  const Eigen::Vector3d mean = sum / double(count);
  const Eigen::Matrix3d covariance = sum_sq / double(count) - mean * mean.transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(covariance, Eigen::EigenvaluesOnly);
  const double lambda = solver.eigenvalues()(0);
  const Eigen::Matrix3d shifted = covariance - lambda * Eigen::Matrix3d::Identity();
  const Eigen::Vector3d c01 = shifted.row(0).cross(shifted.row(1)).transpose();
  const Eigen::Vector3d c02 = shifted.row(0).cross(shifted.row(2)).transpose();
  const Eigen::Vector3d c12 = shifted.row(1).cross(shifted.row(2)).transpose();
  const double n01 = c01.squaredNorm(), n02 = c02.squaredNorm(), n12 = c12.squaredNorm();
  const double largest = std::max({n01, n02, n12});
  // The cross product scales with the two larger eigenvalues; compared with their product it tells a
  // well-defined plane from a line of points.
  const double l1 = solver.eigenvalues()(1) - lambda, l2 = solver.eigenvalues()(2) - lambda;
  if (!(largest > 1e-12 * (l1 * l2) * (l1 * l2)) || !(l1 > 0)) return geometry::fit_plane(points, indices, count);
  geometry::Plane plane;
  plane.point = origin + mean;
  plane.normal = (largest == n01 ? c01 : (largest == n02 ? c02 : c12)) / std::sqrt(largest);
  return plane;
}

constexpr std::size_t kTieReserve = 4;

}  // namespace

struct PointCloudSurface::Impl {
  geometry::KdTree tree;
  std::vector<Point3f> normals;
  PointCloudSurfaceOptions options;
  std::size_t k_max = 0;  // neighbours one query needs (plane and normal)
  float face_cosine = 0;   // cos(face_angle_deg)
  detail::CellGrid grid;   // batch fast path near the surface

  // The k_max nearest by closer() (distance, then index), into out[0 .. k_max + kTieReserve). The tree's
  // own order among equidistant points (coincident samples of two faces along an edge) is arbitrary,
  // so a few more are fetched and the same (distance, index) rule as the grid path picks the k.
  std::size_t tree_neighbours(const Point3f& q, Neighbour* out) const {
    const std::size_t n = tree.k_nearest(q, k_max + kTieReserve, out);
    std::sort(out, out + n, closer);
    return std::min(n, k_max);
  }

  Impl(geometry::KdTree t, std::vector<Point3f> n, const PointCloudSurfaceOptions& o)
      : tree(std::move(t)), normals(std::move(n)), options(o) {}

  // The local plane from neighbours sorted by closer(): the first plane_neighbours give the position
  // (and, for PlaneFit, the normal); the first normal_neighbours give the PCA normal.
  //
  // Near a sharp edge the neighbours split into the nearest one's face and another (their given normals
  // more than face_angle_deg apart). One plane across both would be a chamfer that reads points on a
  // convex edge as flash; the nearest face's plane alone reads a point on the other face as inside it
  // (convex edge) or standing out of it (concave edge, a boss's base). So each face gets its plane and
  // the two combine as the solid does: a convex edge is the intersection of the two half-spaces (the
  // larger signed distance), a concave one their union (the smaller).
  geometry::SurfacePoint fit(const Point3f& query, const Neighbour* sorted, std::size_t found) const {
    const std::vector<Point3f>& points = tree.points();
    const Eigen::Vector3f nearest_normal = geometry::to_eigenf(normals[sorted[0].index]);
    const auto same_face = [&](std::uint32_t index) {
      return geometry::to_eigenf(normals[index]).dot(nearest_normal) >= face_cosine;
    };
    // Indices in ascending order: the plane fit's floating-point sums then depend on the set only.
    const auto split = [&](std::size_t count, std::uint32_t* face, std::size_t& on_face, std::uint32_t* other,
                           std::size_t& off_face) {
      on_face = off_face = 0;
      for (std::size_t i = 0; i < count; ++i)
        (same_face(sorted[i].index) ? face[on_face++] : other[off_face++]) = sorted[i].index;
      std::sort(face, face + on_face);
      std::sort(other, other + off_face);
    };
    std::uint32_t plane_indices[64], other_indices[64];
    std::size_t k_plane = 0, k_other = 0;
    split(std::min(options.plane_neighbours, found), plane_indices, k_plane, other_indices, k_other);
    geometry::Plane plane = face_plane(points, plane_indices, k_plane);
    const std::uint32_t* normal_indices = plane_indices;
    std::size_t k_normal = k_plane;
    std::uint32_t normal_indices_stack[256], normal_other[256];
    if (options.normal == NormalEstimate::Pca && k_plane >= 3) {
      std::size_t unused = 0;
      split(std::min(options.normal_neighbours, found), normal_indices_stack, k_normal, normal_other, unused);
      if (k_normal >= 3) {
        plane.normal = least_squares_plane(points, normal_indices_stack, k_normal).normal;
        normal_indices = normal_indices_stack;
      } else {
        k_normal = k_plane;
      }
    }
    orient(plane, normal_indices, k_normal, sorted[0].index);
    const Eigen::Vector3d q = geometry::to_eigen(query);
    double distance = plane.signed_distance(q) + curvature_correction(q, plane.normal, plane_indices, k_plane);
    if (k_other > 0) {
      geometry::Plane other = face_plane(points, other_indices, k_other);
      orient(other, other_indices, k_other, other_indices[0]);
      const double other_distance = other.signed_distance(q);
      const bool convex = plane.normal.dot(other.point - plane.point) + other.normal.dot(plane.point - other.point) < 0;
      if (convex ? other_distance > distance : other_distance < distance) {
        distance = other_distance;
        plane = other;
      }
    }
    geometry::SurfacePoint out;
    out.signed_distance_mm = distance;
    out.normal = plane.normal;
    out.point = q - distance * plane.normal;
    return out;
  }

  // The plane through the samples cuts a curved surface like a chord: on a convex fillet of radius rho
  // the samples' centroid lies inside the arc by about mean(x^2) / (2 rho) (x: a sample's offset along
  // the plane from the query), so points on the fillet read high, by 0.1-0.2 mm for a 1 mm fillet
  // sampled every 0.5 mm. The given normals measure the curvature: on a surface of curvature H (second
  // fundamental form, outward normal n) a sample at offset x has normal n - H x and height x'Hx / 2 below
  // the tangent plane, so adding mean(x . (n - n_j)) / 2 moves the plane onto the surface at the query.
  // Zero on flat faces, where the normals agree.
  double curvature_correction(const Eigen::Vector3d& q, const Eigen::Vector3d& n, const std::uint32_t* indices,
                              std::size_t count) const {
    if (count == 0) return 0;
    const std::vector<Point3f>& points = tree.points();
    double sum = 0;
    for (std::size_t i = 0; i < count; ++i) {
      const Eigen::Vector3d offset = geometry::to_eigen(points[indices[i]]) - q;
      const Eigen::Vector3d along = offset - offset.dot(n) * n;
      sum += along.dot(n - geometry::to_eigen(normals[indices[i]]));
    }
    return 0.5 * sum / double(count);
  }

  // A face's plane: least squares through its points; with fewer than 3, through their centroid with
  // their mean given normal.
  geometry::Plane face_plane(const std::vector<Point3f>& points, const std::uint32_t* indices, std::size_t count) const {
    if (count >= 3) return least_squares_plane(points, indices, count);
    geometry::Plane plane;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero(), normal = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < count; ++i) {
      centroid += geometry::to_eigen(points[indices[i]]);
      normal += geometry::to_eigen(normals[indices[i]]);
    }
    plane.point = centroid / double(count);
    plane.normal = normal.norm() > 0 ? Eigen::Vector3d(normal.normalized()) : geometry::to_eigen(normals[indices[0]]);
    return plane;
  }

  // Outward is the side the face's given normals agree on; should they cancel out (samples from both
  // sides of a wall thinner than the neighbourhood), the first sample decides.
  void orient(geometry::Plane& plane, const std::uint32_t* indices, std::size_t count, std::uint32_t first) const {
    Eigen::Vector3d agreed = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < count; ++i) agreed += geometry::to_eigen(normals[indices[i]]);
    double side = plane.normal.dot(agreed);
    if (std::abs(side) < 1e-6 * double(count)) side = plane.normal.dot(geometry::to_eigen(normals[first]));
    if (side < 0) plane.normal = -plane.normal;
  }
};

PointCloudSurface::PointCloudSurface(std::vector<Point3f> points, std::vector<Point3f> outward_normals,
                                     const PointCloudSurfaceOptions& options)
    : PointCloudSurface((require(!points.empty(), "point cloud surface: the reference has no points"),
                         geometry::KdTree(std::move(points))),
                        std::move(outward_normals), options) {}

PointCloudSurface::PointCloudSurface(geometry::KdTree tree, std::vector<Point3f> outward_normals,
                                     const PointCloudSurfaceOptions& options) {
  require(options.plane_neighbours >= 3 && options.plane_neighbours <= 64,
          "point cloud surface: plane_neighbours must be in [3, 64], got " + std::to_string(options.plane_neighbours));
  if (options.normal == NormalEstimate::Pca)
    require(options.normal_neighbours >= options.plane_neighbours && options.normal_neighbours <= 256,
            "point cloud surface: normal_neighbours must be in [plane_neighbours = " +
                std::to_string(options.plane_neighbours) + ", 256], got " + std::to_string(options.normal_neighbours));
  require(std::isfinite(options.face_angle_deg) && options.face_angle_deg > 0 && options.face_angle_deg <= 180,
          "point cloud surface: face_angle_deg must be in (0, 180] deg, got " + std::to_string(options.face_angle_deg));
  require(outward_normals.size() == tree.size(),
          "point cloud surface: " + std::to_string(outward_normals.size()) + " normals for " +
              std::to_string(tree.size()) + " reference points (one outward normal per point needed)");
  const std::size_t k_max =
      options.normal == NormalEstimate::Pca ? options.normal_neighbours : options.plane_neighbours;
  require(tree.size() >= k_max, "point cloud surface: the reference has " + std::to_string(tree.size()) +
                                      " points, fewer than the " + std::to_string(k_max) + " neighbours a local plane needs");
  for (std::size_t i = 0; i < outward_normals.size(); ++i) {
    const Eigen::Vector3d n = geometry::to_eigen(outward_normals[i]);
    require(n.allFinite() && std::abs(n.norm() - 1.0) < 0.01,
            "point cloud surface: normal " + std::to_string(i) + " is not a unit vector (length " +
                std::to_string(n.norm()) + ")");
  }
  impl_ = std::make_unique<Impl>(std::move(tree), std::move(outward_normals), options);
  impl_->k_max = k_max;
  impl_->face_cosine = static_cast<float>(std::cos(options.face_angle_deg * M_PI / 180.0));
  // Grid cells of 1.5 times the typical k-th neighbour distance: a query on the surface then has its k
  // nearest well inside its 3x3x3 block (the block reaches at least one cell beyond the query), and
  // flash up to about that distance off the surface still avoids the KD-tree; the block holds ~50 points.
  const std::vector<Point3f>& reference = impl_->tree.points();
  const std::size_t stride = std::max<std::size_t>(1, reference.size() / 2000);
  std::vector<float> radius;
  std::vector<Neighbour> found(k_max + 1);
  for (std::size_t i = 0; i < reference.size(); i += stride) {
    const std::size_t n = impl_->tree.k_nearest(reference[i], k_max + 1, found.data());
    radius.push_back(std::sqrt(found[n - 1].squared_distance_mm2));
  }
  const auto mid = radius.begin() + static_cast<std::ptrdiff_t>(radius.size() / 2);
  std::nth_element(radius.begin(), mid, radius.end());
  if (*mid > 0) impl_->grid = detail::CellGrid(reference, 1.5 * double(*mid));
}

PointCloudSurface::~PointCloudSurface() = default;
PointCloudSurface::PointCloudSurface(PointCloudSurface&&) noexcept = default;
PointCloudSurface& PointCloudSurface::operator=(PointCloudSurface&&) noexcept = default;

std::size_t PointCloudSurface::size() const { return impl_->tree.size(); }
const std::vector<Point3f>& PointCloudSurface::points() const { return impl_->tree.points(); }
const std::vector<Point3f>& PointCloudSurface::normals() const { return impl_->normals; }
const PointCloudSurfaceOptions& PointCloudSurface::options() const { return impl_->options; }

geometry::SurfacePoint PointCloudSurface::closest(const Point3f& query) const {
  std::vector<Neighbour> found(impl_->k_max + kTieReserve);
  return impl_->fit(query, found.data(), impl_->tree_neighbours(query, found.data()));
}

std::vector<float> PointCloudSurface::signed_distances(const std::vector<Point3f>& queries) const {
  const Impl& impl = *impl_;
  if (!impl.grid.enabled()) {  // a reference too large for the grid's range: KD-tree only
    std::vector<float> out(queries.size());
    geometry::parallel_for(queries.size(), [&](std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) out[i] = static_cast<float>(closest(queries[i]).signed_distance_mm);
    });
    return out;
  }
  // Grid-aligned Morton order: the queries of one cell are consecutive, so a cell's block is gathered
  // once per run of queries instead of once per query.
  const std::vector<std::uint32_t> order = geometry::morton_order(queries, impl.grid.origin_mm(), impl.grid.cell_mm());
  std::vector<float> out(queries.size());
  const std::size_t k = impl.k_max;
  geometry::parallel_for(queries.size(), [&](std::size_t begin, std::size_t end) {
    detail::CellGrid::Block block;
    std::vector<float> d2;
    std::vector<Neighbour> best(k + kTieReserve);
    std::vector<std::uint64_t> keys(k + 1);
    detail::CellGrid::Cell current{-1, -1, -1}, cell;
    for (std::size_t i = begin; i < end; ++i) {
      // The queries are visited out of their memory order: fetch a few ahead.
      if (i + 8 < end) {
        __builtin_prefetch(&queries[order[i + 8]]);
        __builtin_prefetch(&out[order[i + 8]], 1);
      }
      const Point3f& q = queries[order[i]];
      std::size_t found = 0;
      if (impl.grid.cell_of(q, cell)) {
        if (cell != current) {
          impl.grid.gather_block(cell, block);
          d2.resize(block.size());
          current = cell;
        }
        const std::size_t m = block.size();
        const float* bx = block.x.data();
        const float* by = block.y.data();
        const float* bz = block.z.data();
        float* dd = d2.data();
        for (std::size_t j = 0; j < m; ++j) {  // vectorizes
          const float dx = bx[j] - q.x, dy = by[j] - q.y, dz = bz[j] - q.z;
          dd[j] = dx * dx + dy * dy + dz * dz;
        }
        // The k smallest (distance, index) keys by insertion into a sorted array. A non-negative float's
        // bits order like the float, so one integer compare orders by distance, then index.
        for (std::size_t j = 0; j < m; ++j) {
          std::uint32_t bits;
          std::memcpy(&bits, &dd[j], sizeof bits);
          const std::uint64_t key = (std::uint64_t(bits) << 32) | block.index[j];
          if (found == k && key >= keys[k - 1]) continue;
          std::size_t at = found < k ? found++ : k - 1;
          while (at > 0 && key < keys[at - 1]) {
            keys[at] = keys[at - 1];
            --at;
          }
          keys[at] = key;
        }
        for (std::size_t j = 0; j < found; ++j) {
          const auto bits = static_cast<std::uint32_t>(keys[j] >> 32);
          float distance2;
          std::memcpy(&distance2, &bits, sizeof distance2);
          best[j] = Neighbour{static_cast<std::uint32_t>(keys[j] & 0xffffffffu), distance2};
        }
        // Exact only if nothing outside the block can be closer than the k-th; the margin covers float
        // rounding of the distances (1e-6 mm relative to coordinates of ~100 mm).
        const double clearance = impl.grid.block_clearance(q, cell) - 1e-4;
        if (found == k && !(clearance > 0 && double(best[k - 1].squared_distance_mm2) < clearance * clearance)) found = 0;
      }
      if (found < k) found = impl.tree_neighbours(q, best.data());
      out[order[i]] = static_cast<float>(impl.fit(q, best.data(), found).signed_distance_mm);
    }
  });
  return out;
}

std::vector<float> signed_distances(const geometry::Surface& surface, const std::vector<Point3f>& points) {
  if (const auto* cloud_surface = dynamic_cast<const PointCloudSurface*>(&surface))
    return cloud_surface->signed_distances(points);
  const std::vector<std::uint32_t> order = geometry::morton_order(points);
  std::vector<float> out(points.size());
  geometry::parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i)
      out[order[i]] = static_cast<float>(surface.closest(points[order[i]]).signed_distance_mm);
  });
  return out;
}

}  // namespace deflash::segmentation
