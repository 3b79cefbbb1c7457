#pragma once
// Small geometric value types and free functions shared by registration, segmentation and path fitting.
//
// Frames: a transform named T_a_to_b maps coordinates in frame a to frame b (p_b = T_a_to_b * p_a),
// 4x4 homogeneous, rotation + translation in mm.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "deflash/core/point_cloud.hpp"

namespace deflash::geometry {

class KdTree;

inline Eigen::Vector3d to_eigen(const Point3f& p) { return {p.x, p.y, p.z}; }
inline Eigen::Vector3f to_eigenf(const Point3f& p) { return {p.x, p.y, p.z}; }
inline Point3f to_point(const Eigen::Vector3d& v) {
  return {static_cast<float>(v.x()), static_cast<float>(v.y()), static_cast<float>(v.z())};
}
inline Point3f to_point(const Eigen::Vector3f& v) { return {v.x(), v.y(), v.z()}; }

using Transform = Eigen::Matrix4d;  // homogeneous, mm

Point3f apply(const Transform& T, const Point3f& p);
std::vector<Point3f> apply(const Transform& T, const std::vector<Point3f>& points);
// Rotates directions (normals) only.
std::vector<Point3f> rotate(const Transform& T, const std::vector<Point3f>& directions);
Transform inverse_rigid(const Transform& T);
// Rotation angle of R_a^T R_b in degrees, and translation difference in mm: for comparing two poses.
double rotation_difference_deg(const Transform& a, const Transform& b);
double translation_difference_mm(const Transform& a, const Transform& b);
// Nearest proper rotation (SVD) to the 3x3 block; keeps floating drift out of composed transforms.
Transform orthonormalized(const Transform& T);

// Each occupied voxel (edge voxel_mm, grid anchored at the origin) replaced by the centroid of its points.
// Output order: voxels sorted by (x, y, z) index, so the result is deterministic. `representative`
// (optional) receives for every centroid one input index: the voxel's first point in input order.
// Throws Error for voxel_mm <= 0 or a grid so fine that voxel indices would overflow 21 bits per axis.
std::vector<Point3f> voxel_downsample(const std::vector<Point3f>& points, float voxel_mm,
                                      std::vector<std::uint32_t>* representative = nullptr);

// A plane through `point` with unit `normal` (sign arbitrary unless oriented by the caller).
struct Plane {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
  double signed_distance(const Eigen::Vector3d& q) const { return normal.dot(q - point); }
};

// Least-squares (total, orthogonal) plane through the given points: centroid and the eigenvector of the
// smallest eigenvalue of their covariance. `curvature` (optional) gets lambda_min / (sum of lambdas),
// 0 for a perfect plane, 1/3 for isotropic scatter. Needs >= 3 points; degenerate input (collinear,
// coincident) gives a normal of the remaining freedom, never NaN.
Plane fit_plane(const std::vector<Point3f>& points, const std::uint32_t* indices, std::size_t count,
                double* curvature = nullptr);
Plane fit_plane(const Point3f* points, std::size_t count, double* curvature = nullptr);

// PCA normal of each point from its k nearest neighbours in `tree` (which holds `points` or a superset
// cloud); unit length, unoriented. Parallel, deterministic.
std::vector<Point3f> estimate_normals(const std::vector<Point3f>& points, const KdTree& tree, std::size_t k);

// Orients unoriented normals consistently over the surface (propagation along a k-nearest-neighbour
// graph along its surest links first, as in Hoppe et al. 1992, with a link measure that also holds across
// sharp edges: see surface_normals.hpp), then flips every connected
// piece so that most of its normals point away from the piece's centroid: outward on a closed part.
void orient_outward(std::vector<Point3f>& normals, const std::vector<Point3f>& points, const KdTree& tree,
                    std::size_t k = 10);

}  // namespace deflash::geometry
