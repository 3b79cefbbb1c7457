#include "deflash/geometry/geometry.hpp"

#include <algorithm>
#include <limits>
#include <cmath>
#include <numeric>

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#include "deflash/core/error.hpp"
#include "deflash/geometry/kd_tree.hpp"
#include "deflash/geometry/parallel.hpp"
#include "deflash/geometry/spatial_order.hpp"
#include "orientation.hpp"

namespace deflash::geometry {

Point3f apply(const Transform& T, const Point3f& p) {
  const Eigen::Vector3d q = T.topLeftCorner<3, 3>() * to_eigen(p) + T.topRightCorner<3, 1>();
  return to_point(q);
}

std::vector<Point3f> apply(const Transform& T, const std::vector<Point3f>& points) {
  std::vector<Point3f> out(points.size());
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const Eigen::Vector3d t = T.topRightCorner<3, 1>();
  parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) out[i] = to_point(Eigen::Vector3d(R * to_eigen(points[i]) + t));
  });
  return out;
}

std::vector<Point3f> rotate(const Transform& T, const std::vector<Point3f>& directions) {
  std::vector<Point3f> out(directions.size());
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  parallel_for(directions.size(), [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) out[i] = to_point(Eigen::Vector3d(R * to_eigen(directions[i])));
  });
  return out;
}

Transform inverse_rigid(const Transform& T) {
  Transform inv = Transform::Identity();
  const Eigen::Matrix3d Rt = T.topLeftCorner<3, 3>().transpose();
  inv.topLeftCorner<3, 3>() = Rt;
  inv.topRightCorner<3, 1>() = -Rt * T.topRightCorner<3, 1>();
  return inv;
}

double rotation_difference_deg(const Transform& a, const Transform& b) {
  const Eigen::Matrix3d R = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  const double c = std::clamp((R.trace() - 1.0) / 2.0, -1.0, 1.0);
  // acos loses precision near 0; the sine from the skew part keeps small angles exact.
  const Eigen::Vector3d s(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(s.norm() / 2.0, c) * 180.0 / M_PI;
}

double translation_difference_mm(const Transform& a, const Transform& b) {
  return (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm();
}

Transform orthonormalized(const Transform& T) {
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(T.topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d R = svd.matrixU() * svd.matrixV().transpose();
  if (R.determinant() < 0) {
    Eigen::Matrix3d U = svd.matrixU();
    U.col(2) *= -1;
    R = U * svd.matrixV().transpose();
  }
  Transform out = T;
  out.topLeftCorner<3, 3>() = R;
  out.row(3) << 0, 0, 0, 1;
  return out;
}

namespace {

constexpr int kVoxelBits = 21;  // per axis
constexpr std::int64_t kVoxelOffset = std::int64_t(1) << (kVoxelBits - 1);

// floor() as an integer without a libm call (no SSE4.1 rounding in the baseline x86-64 target); equal to
// std::floor for every value in the voxel index range.
inline std::int64_t floor_to_int(double v) {
  const auto i = static_cast<std::int64_t>(v);
  return i - (v < static_cast<double>(i) ? 1 : 0);
}

}  // namespace

std::vector<Point3f> voxel_downsample(const std::vector<Point3f>& points, float voxel_mm,
                                      std::vector<std::uint32_t>* representative) {
  require(voxel_mm > 0 && std::isfinite(voxel_mm),
          "voxel downsampling: voxel size must be > 0 mm (got " + std::to_string(voxel_mm) + " mm)");
  if (representative) representative->clear();
  if (points.empty()) return {};
  require(points.size() < std::numeric_limits<std::uint32_t>::max(), "voxel downsampling: more than 2^32 - 1 points");
  const double inv = 1.0 / voxel_mm;
  const std::size_t n = points.size();
  // 21 bits per axis: one 63-bit key orders the voxels by (x, y, z) index.
  std::vector<std::uint64_t> keys(n);
  bool in_range = true;
  parallel_for(n, [&](std::size_t begin, std::size_t end) {
    bool ok = true;
    const std::int64_t limit = std::int64_t(1) << kVoxelBits;
    for (std::size_t i = begin; i < end; ++i) {
      const double vx = points[i].x * inv, vy = points[i].y * inv, vz = points[i].z * inv;
      // Out-of-range coordinates must not reach the integer conversion (undefined behaviour).
      constexpr double kBound = double(std::int64_t(1) << kVoxelBits);
      if (!(std::abs(vx) < kBound && std::abs(vy) < kBound && std::abs(vz) < kBound)) {
        ok = false;
        keys[i] = 0;
        continue;
      }
      const std::int64_t ix = floor_to_int(vx) + kVoxelOffset;
      const std::int64_t iy = floor_to_int(vy) + kVoxelOffset;
      const std::int64_t iz = floor_to_int(vz) + kVoxelOffset;
      ok = ok && ix >= 0 && iy >= 0 && iz >= 0 && ix < limit && iy < limit && iz < limit;
      keys[i] = (std::uint64_t(ix) << (2 * kVoxelBits)) | (std::uint64_t(iy) << kVoxelBits) | std::uint64_t(iz);
    }
    if (!ok) in_range = false;
  });
  require(in_range, "voxel downsampling: voxel size " + std::to_string(voxel_mm) +
                        " mm is too small for the cloud's coordinates (over 2^20 voxels from the origin)");
  // One pass in input order through an open-addressing table of the occupied voxels: each voxel's sum
  // gets its points in input order (so the result is exactly reproducible), without sorting all n
  // points; only the occupied voxels are sorted afterwards, for a deterministic output order.
  constexpr std::uint64_t kEmpty = ~std::uint64_t(0);  // valid keys use 63 bits
  std::size_t capacity = 1024;
  int capacity_bits = 10;
  while (capacity < n / 4) {
    capacity <<= 1;
    ++capacity_bits;
  }
  std::vector<std::uint64_t> table_key(capacity, kEmpty);
  std::vector<std::uint32_t> table_slot(capacity);
  std::vector<std::uint64_t> slot_key;
  std::vector<Eigen::Vector3d> sum;
  std::vector<std::uint32_t> count, first;
  auto find = [&](std::uint64_t key) {
    // Fibonacci hashing: the top bits of the product depend on every key bit (x, y and z).
    std::size_t h = static_cast<std::size_t>((key * 0x9E3779B97F4A7C15ull) >> (64 - capacity_bits));
    while (table_key[h] != kEmpty && table_key[h] != key) h = (h + 1) & (capacity - 1);
    return h;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t key = keys[i];
    std::size_t h = find(key);
    if (table_key[h] == kEmpty) {
      if (2 * (slot_key.size() + 1) > capacity) {  // keep the load under 1/2: grow and re-insert
        capacity <<= 1;
        ++capacity_bits;
        table_key.assign(capacity, kEmpty);
        table_slot.resize(capacity);
        for (std::uint32_t s = 0; s < slot_key.size(); ++s) {
          const std::size_t g = find(slot_key[s]);
          table_key[g] = slot_key[s];
          table_slot[g] = s;
        }
        h = find(key);
      }
      table_key[h] = key;
      table_slot[h] = static_cast<std::uint32_t>(slot_key.size());
      slot_key.push_back(key);
      sum.push_back(Eigen::Vector3d::Zero());
      count.push_back(0);
      first.push_back(static_cast<std::uint32_t>(i));
    }
    const std::uint32_t s = table_slot[h];
    sum[s] += to_eigen(points[i]);
    ++count[s];
  }
  std::vector<std::uint32_t> order(slot_key.size());
  for (std::uint32_t s = 0; s < order.size(); ++s) order[s] = s;
  std::sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) { return slot_key[a] < slot_key[b]; });
  std::vector<Point3f> out(order.size());
  if (representative) representative->resize(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::uint32_t s = order[k];
    out[k] = to_point(Eigen::Vector3d(sum[s] / double(count[s])));
    if (representative) (*representative)[k] = first[s];
  }
  return out;
}

namespace {

Plane plane_from_moments(const Eigen::Vector3d& mean, const Eigen::Matrix3d& covariance, double* curvature) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(covariance);
  Plane plane;
  plane.point = mean;
  Eigen::Vector3d n = solver.eigenvectors().col(0);
  if (!n.allFinite() || n.norm() < 0.5) n = Eigen::Vector3d::UnitZ();
  plane.normal = n.normalized();
  if (curvature) {
    const Eigen::Vector3d l = solver.eigenvalues().cwiseMax(0.0);
    const double sum = l.sum();
    *curvature = sum > 0 ? l(0) / sum : 0.0;
  }
  return plane;
}

}  // namespace

Plane fit_plane(const std::vector<Point3f>& points, const std::uint32_t* indices, std::size_t count, double* curvature) {
  require(count >= 3, "plane fit: needs at least 3 points");
  // Centred on the first point: keeps the covariance accurate far from the origin.
  const Eigen::Vector3d origin = to_eigen(points[indices[0]]);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d d = to_eigen(points[indices[i]]) - origin;
    sum += d;
    sum_sq += d * d.transpose();
  }
  const Eigen::Vector3d mean = sum / double(count);
  const Eigen::Matrix3d covariance = sum_sq / double(count) - mean * mean.transpose();
  return plane_from_moments(origin + mean, covariance, curvature);
}

Plane fit_plane(const Point3f* points, std::size_t count, double* curvature) {
  require(count >= 3, "plane fit: needs at least 3 points");
  const Eigen::Vector3d origin = to_eigen(points[0]);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_sq = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < count; ++i) {
    const Eigen::Vector3d d = to_eigen(points[i]) - origin;
    sum += d;
    sum_sq += d * d.transpose();
  }
  const Eigen::Vector3d mean = sum / double(count);
  const Eigen::Matrix3d covariance = sum_sq / double(count) - mean * mean.transpose();
  return plane_from_moments(origin + mean, covariance, curvature);
}

std::vector<Point3f> estimate_normals(const std::vector<Point3f>& points, const KdTree& tree, std::size_t k) {
  require(k >= 3, "normal estimation: needs k >= 3 neighbours");
  std::vector<Point3f> normals(points.size());
  const std::vector<Point3f>& cloud = tree.points();
  parallel_for(points.size(), [&](std::size_t begin, std::size_t end) {
    std::vector<Neighbour> found(k);
    std::vector<std::uint32_t> indices(k);
    for (std::size_t i = begin; i < end; ++i) {
      const std::size_t n = tree.k_nearest(points[i], k, found.data());
      if (n < 3) {
        normals[i] = Point3f{0, 0, 1};
        continue;
      }
      for (std::size_t j = 0; j < n; ++j) indices[j] = found[j].index;
      normals[i] = to_point(fit_plane(cloud, indices.data(), n).normal);
    }
  });
  return normals;
}

void orient_outward(std::vector<Point3f>& normals, const std::vector<Point3f>& points, const KdTree& tree,
                    std::size_t k) {
  require(normals.size() == points.size() && tree.size() == points.size(),
          "orient normals: the tree must hold exactly the points, one normal each");
  require(k >= 1 && k < 256, "orient normals: k must be in [1, 255]");
  const std::size_t n = points.size();
  std::vector<std::uint32_t> neighbours(n * k, 0);
  std::vector<std::uint8_t> neighbour_count(n, 0);
  const std::vector<std::uint32_t> order = morton_order(points);  // cache-friendly queries, same results
  parallel_for(n, [&](std::size_t begin, std::size_t end) {
    std::vector<Neighbour> found(k + 1);
    for (std::size_t position = begin; position < end; ++position) {
      const std::size_t i = order[position];
      const std::size_t m = tree.k_nearest(points[i], k + 1, found.data());
      std::size_t c = 0;
      for (std::size_t j = 0; j < m && c < k; ++j)
        if (found[j].index != i) neighbours[i * k + c++] = found[j].index;
      neighbour_count[i] = static_cast<std::uint8_t>(c);
    }
  });
  detail::orient_over_graph(normals, points, neighbours, neighbour_count, k);
}

}  // namespace deflash::geometry
