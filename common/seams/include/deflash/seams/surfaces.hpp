#pragma once
// The part's surface split along the features into regions, each modelled as a least-squares
// tensor-product B-spline surface (the CAD model polishing paths are planned on).
//
// Regions: the grid cells outside every feature's footprint (its base plus a margin), 4-connected over the
// grid; a missing cell (no return) joins its neighbours, so dropouts and lost profiles do not split a region.
// Parameters: each region's points projected onto its principal plane (PCA), (u, v) along the first two
// principal axes, the box widened by extension_mm on every side so the surface also spans the features
// beside it (where polishing passes run), mapped to [0, 1]^2.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "deflash/core/point_cloud.hpp"
#include "deflash/pathfit/bspline_surface.hpp"

namespace deflash::seams {

struct RegionOptions {
  std::size_t min_points = 2000;     // smaller regions (slivers at the scan's edge) get no surface
  int degree_u = 3, degree_v = 3;
  double control_spacing_mm = 5;     // control points per direction = extent / spacing + degree, 4..40
  int control_points_u = 0, control_points_v = 0;  // > 0: fixed counts instead
  double smoothing = 1e-6;           // pathfit::SurfaceFitOptions::smoothing
  double extension_mm = 6;           // parameter box widened by this on every side
  std::size_t max_fit_points = 60000;  // fitted on an even subset of at most this many; RMSD over all
};

void validate(const RegionOptions& options);

struct Region {
  int id = 0;                           // 1, 2, ... in the order of their first grid cell
  std::vector<std::uint32_t> points;    // scan indices
  pathfit::BsplineSurface surface;      // scan frame, mm
  // The parameter map: u = ((p - origin) . u_axis - u_min) / (u_max - u_min), likewise v.
  Eigen::Vector3d origin_scan = Eigen::Vector3d::Zero(), u_axis_scan = Eigen::Vector3d::UnitX(),
                  v_axis_scan = Eigen::Vector3d::UnitY();
  double u_min_mm = 0, u_max_mm = 1, v_min_mm = 0, v_max_mm = 1;
  double rmsd_mm = 0;                   // over all its points, at their parameters
  double max_error_mm = 0;
  std::size_t fitted_points = 0;

  Eigen::Vector2d parameters_of(const Eigen::Vector3d& p_scan) const;  // not clamped
};

struct RegionResult {
  std::vector<Region> regions;
  std::size_t small_regions = 0;        // too small for a surface
};

// footprint: per scan point, the feature id holding it, -1 for a point to leave out, or 0 (FeatureResult::footprint).
// Throws Error for an unorganized scan, mismatched sizes, invalid options.
RegionResult fit_regions(const PointCloud& scan, const std::vector<int>& footprint, const RegionOptions& options = {});

// The surface point nearest to p_scan over all regions (closest_parameters from its parameter-plane
// projection), with its unit normal oriented like `up`. Returns the region's index, -1 when there is none.
int closest_surface_point(const std::vector<Region>& regions, const Eigen::Vector3d& p_scan, const Eigen::Vector3d& up,
                          Eigen::Vector3d& point_scan, Eigen::Vector3d& normal_scan);

}  // namespace deflash::seams
