#pragma once
// Tensor-product B-spline surfaces in 3D (mm) and their least-squares fit to scattered points with known
// parameters (The NURBS Book, Piegl & Tiller: A2.1 span search, A2.2/A2.3 basis functions and derivatives,
// section 3.4 surface evaluation, section 9.4.3 surface approximation), plus a closest-point projection.
#include <cstddef>
#include <vector>

#include <Eigen/Core>

namespace deflash::pathfit {

// S(u, v) = sum_i sum_j N_{i,p}(u) N_{j,q}(v) w_ij P_ij / sum w N N, clamped knots, (u, v) in [0, 1]^2.
struct BsplineSurface {
  int degree_u = 3, degree_v = 3;
  std::vector<double> knots_u, knots_v;            // clamped, non-decreasing, from 0 to 1
  int count_u = 0, count_v = 0;                    // control points along u and along v
  std::vector<Eigen::Vector3d> control_points;     // mm; index i_u + count_u * i_v (u fastest, as IGES 128 lists them)
  std::vector<double> weights;                     // one per control point, > 0 (all 1 for fits)
  Eigen::Vector3d evaluate(double u, double v) const;           // u, v clamped into [0, 1]
  // S and its first partial derivatives at (u, v).
  void derivatives(double u, double v, Eigen::Vector3d& S, Eigen::Vector3d& S_u, Eigen::Vector3d& S_v) const;
  Eigen::Vector3d normal(double u, double v) const;             // unit S_u x S_v
};
void check(const BsplineSurface& surface);   // Error naming the broken invariant
struct SurfaceFitOptions {
  int degree_u = 3, degree_v = 3;
  int control_points_u = 12, control_points_v = 12;   // >= degree + 1
  // Weight of a thin-plate-like penalty on second differences of the control net, relative to the data term
  // (both normalised: data by point count, penalty by term count). Keeps control points bounded where a
  // region has no data (holes, non-rectangular regions) without measurably biasing the fit where it has data.
  double smoothing = 1e-6;
};
void validate(const SurfaceFitOptions& options);
struct SurfaceFit {
  BsplineSurface surface;
  double rmsd_mm = 0;       // sqrt(mean |q_i - S(u_i, v_i)|^2) at the points' own parameters
  double max_error_mm = 0;
  std::size_t point_count = 0;
};
// points (mm) with their parameters uv in [0, 1]^2 (same size). Uniform clamped knots in both directions.
// Error for mismatched sizes, parameters outside [0, 1] or non-finite, fewer points than control points,
// invalid options. Parallel (deterministic: per-block normal equations summed in block order, see
// common/geometry/include/deflash/geometry/parallel.hpp), sparse-aware: each point touches (p+1)(q+1) basis values.
SurfaceFit fit_surface(const std::vector<Eigen::Vector3d>& points, const std::vector<Eigen::Vector2d>& uv,
                       const SurfaceFitOptions& options = {});
// Parameters of the point of `surface` closest to q, by Newton iteration from uv_start, kept inside [0, 1]^2.
Eigen::Vector2d closest_parameters(const BsplineSurface& surface, const Eigen::Vector3d& q, Eigen::Vector2d uv_start);

}  // namespace deflash::pathfit
