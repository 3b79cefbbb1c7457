#pragma once
// A grinding simulator: what a scan of the part looks like after the robot ground along a path, with the
// exact truth of what is left. For tests, the demo and the benchmark of the post-grind verification.
//
// The model. Every scan point within tool.reach_mm of the path (the band the wheel sweeps) is placed at its
// foot on the nominal (reference) surface and given the height of the material left there, along the
// outward normal, plus fresh Gaussian noise: the ground surface is new, so is its scan. A point that was
// flash (signed distance above flash_threshold_mm) is cut down to the wheel's level at its arc length s
// along the path; a body point stays on the nominal surface. The level after k passes is
// max(0, H - k x depth_per_pass_mm), H the highest flash in the band (each pass goes one depth deeper, like
// the process plan's passes); under-ground spans leave at least their residual_mm; a gouge dips below the
// nominal surface by the wheel's circle (radius wheel_radius_mm) around its s, across gouge.half_width_mm
// of the band. Points outside the band are kept as they were. Finally the whole scan may be moved
// (T_scan_to_post: the part taken off the fixture and put back), as a second scan would be.
//
// Frames: the input scan and the path are in the scan frame of the original job; the reference surface in
// the reference frame, T_reference_to_scan between them (p_scan = T p_reference); the output scan in the
// "post" frame (p_post = T_scan_to_post p_scan). Lengths mm. Deterministic for a given seed.
#include <cstdint>
#include <optional>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "deflash/core/point_cloud.hpp"
#include "deflash/geometry/surface.hpp"
#include "deflash/pathfit/nurbs.hpp"

namespace deflash::synthetic {

struct GrindingTool {
  double wheel_radius_mm = 25;
  double depth_per_pass_mm = 0.5;
  int passes_run = -1;        // -1: as many as needed to reach the nominal surface
  double reach_mm = 5;        // half width of the band around the path the wheel sweeps
};

struct UnderGroundSpan {       // the tool left residual_mm of flash on [s_from_mm, s_to_mm) of the path
  double s_from_mm = 0, s_to_mm = 0;
  double residual_mm = 0;
};

struct Gouge {                 // the wheel dipped depth_mm below the nominal surface at s_mm
  double s_mm = 0;
  double depth_mm = 0;
  double half_width_mm = 2;    // across the path
};

struct GrindOptions {
  GrindingTool tool;
  std::vector<UnderGroundSpan> under_ground;
  std::optional<Gouge> gouge;
  // Non-empty: the wheel touches the part only on these [s_from_mm, s_to_mm) spans (a re-grind plan; a span
  // with s_from > s_to wraps past s = 0), elsewhere the points are kept as they were.
  std::vector<std::pair<double, double>> only_spans;
  double flash_threshold_mm = 0.1;  // points higher than this above the nominal surface are flash
  double noise_sigma_mm = 0.02;     // of the ground surface's scan, isotropic per axis
  std::uint32_t seed = 1;
  Eigen::Matrix4d T_scan_to_post = Eigen::Matrix4d::Identity();
};

struct GrindResult {
  PointCloud scan;                      // frame "scan" (of the post-grind scan), input order
  Eigen::Matrix4d T_reference_to_post = Eigen::Matrix4d::Identity();
  // Per point, in scan order (the truth the verification is measured against), in the band:
  std::vector<float> residual_mm;       // material left above the nominal surface, >= 0, without noise
  std::vector<float> gouge_mm;          // material missing below it, >= 0
  // (outside the band both are 0; on band points outside only_spans, the point's distance to the nominal
  // surface beyond flash_threshold_mm, noise included)
  std::vector<float> s_mm;              // arc length along the path; -1 outside the band
  double flash_top_mm = 0;              // H: the highest flash in the band before grinding
  int passes_needed = 0;                // to reach the nominal surface at depth_per_pass_mm
};

// The wheel's level (height above the nominal surface it cut down to) at arc length s.
double grind_level_mm(const GrindOptions& options, double flash_top_mm, double s_mm, double path_length_mm);

// Throws Error for an empty scan or invalid options (naming the option).
GrindResult grind(const PointCloud& scan, const geometry::Surface& reference_surface,
                  const Eigen::Matrix4d& T_reference_to_scan, const pathfit::Nurbs& path_scan,
                  const GrindOptions& options);

}  // namespace deflash::synthetic
