#pragma once
// How close a pipeline run came to a synthetic casting's ground truth: the figures the tests assert and
// the benchmark records. Plain values in, plain values out (no pipeline types), in mm and degrees.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "deflash/synthetic/casting.hpp"

namespace deflash::evaluation {

struct CastingScore {
  double rotation_error_deg = 0;
  double translation_error_mm = 0;
  // Flash against the truth: the true flash is every fin point whose true height exceeds the tolerance.
  std::size_t true_flash = 0, predicted_flash = 0, true_positives = 0;
  double precision = 0, recall = 0;
  // |measured - true| height over the predicted flash points that are fin points (mm).
  double height_mean_abs_error_mm = 0, height_max_abs_error_mm = 0;
  // Path samples against the true parting line (mm): mean and max distance of the path to the contour,
  // and the largest distance of a contour point to the path (a path that misses a span shows here).
  double path_mean_distance_mm = 0, path_max_distance_mm = 0, contour_max_distance_to_path_mm = 0;
};

// scan-frame path samples may be empty (no path): the path figures then stay 0.
CastingScore score_casting(const synthetic::Casting& truth, const Eigen::Matrix4d& T_reference_to_scan,
                           const std::vector<std::uint32_t>& flash_indices,
                           const std::vector<float>& measured_height_mm_per_scan_point,
                           const std::vector<Eigen::Vector3d>& path_samples_scan, double tolerance_mm);

// Distance of each point to a closed polyline (mm).
std::vector<double> distances_to_closed_polyline(const std::vector<Eigen::Vector3d>& points,
                                                 const std::vector<Eigen::Vector3d>& polyline);

}  // namespace deflash::evaluation
