#include <cmath>
#include <string>

#include "deflash/core/error.hpp"
#include "deflash/registration/registration.hpp"
#include "deflash/core/format.hpp"
#include "internal.hpp"

namespace deflash::registration {
namespace {

std::string value(double v) { return format_fixed(v, 6); }

void require_option(bool ok, const std::string& name, const std::string& got, const std::string& rule) {
  require(ok, "registration options: " + name + " = " + got + " " + rule);
}

void require_auto_or_positive_mm(double v, const std::string& name) {
  require_option(std::isfinite(v) && v >= 0, name, value(v) + " mm", "must be 0 (auto) or a positive size in mm");
}

}  // namespace

void validate(const RegistrationOptions& o) {
  const SamplingOptions& s = o.sampling;
  require_auto_or_positive_mm(s.coarse_voxel_mm, "sampling.coarse_voxel_mm");
  require_auto_or_positive_mm(s.fine_voxel_mm, "sampling.fine_voxel_mm");
  require_option(std::isfinite(s.target_voxel_mm), "sampling.target_voxel_mm", value(s.target_voxel_mm) + " mm",
                 "must be finite (0: auto, < 0: keep every reference point)");
  require_auto_or_positive_mm(s.feature_radius_mm, "sampling.feature_radius_mm");
  if (s.coarse_voxel_mm > 0 && s.fine_voxel_mm > 0)
    require_option(s.fine_voxel_mm <= s.coarse_voxel_mm, "sampling.fine_voxel_mm", value(s.fine_voxel_mm) + " mm",
                   "must not exceed sampling.coarse_voxel_mm (" + value(s.coarse_voxel_mm) + " mm)");
  require_option(s.normal_neighbours >= 5 && s.normal_neighbours <= 200, "sampling.normal_neighbours",
                 std::to_string(s.normal_neighbours), "must lie in [5, 200]");
  require_option(s.feature_max_neighbours >= 5 && s.feature_max_neighbours <= 1000, "sampling.feature_max_neighbours",
                 std::to_string(s.feature_max_neighbours), "must lie in [5, 1000]");

  require_option(o.matching.min_mutual_correspondences >= 3, "matching.min_mutual_correspondences",
                 std::to_string(o.matching.min_mutual_correspondences), "must be at least 3");

  const RansacOptions& r = o.ransac;
  require_option(r.max_iterations >= 1, "ransac.max_iterations", std::to_string(r.max_iterations), "must be at least 1");
  require_option(std::isfinite(r.confidence) && r.confidence > 0 && r.confidence < 1, "ransac.confidence",
                 value(r.confidence), "must lie in (0, 1)");
  require_auto_or_positive_mm(r.distance_mm, "ransac.distance_mm");
  require_option(std::isfinite(r.edge_length_similarity) && r.edge_length_similarity > 0 &&
                     r.edge_length_similarity < 1,
                 "ransac.edge_length_similarity", value(r.edge_length_similarity), "must lie in (0, 1)");
  require_option(std::isfinite(r.min_edge_length_voxels) && r.min_edge_length_voxels >= 0,
                 "ransac.min_edge_length_voxels", value(r.min_edge_length_voxels), "must be >= 0 (coarse voxels)");
  require_option(r.rescore_hypotheses >= 1 && r.rescore_hypotheses <= 1000, "ransac.rescore_hypotheses",
                 std::to_string(r.rescore_hypotheses), "must lie in [1, 1000]");

  const IcpOptions& icp = o.fine.icp;
  require_option(std::isfinite(icp.kernel_scale_mm) && icp.kernel_scale_mm >= 0, "fine.icp.kernel_scale_mm",
                 value(icp.kernel_scale_mm) + " mm", "must be 0 (adaptive) or a positive scale in mm");
  require_option(std::isfinite(icp.initial_kernel_scale_mm) && icp.initial_kernel_scale_mm >= 0,
                 "fine.icp.initial_kernel_scale_mm", value(icp.initial_kernel_scale_mm) + " mm",
                 "must be 0 (the correspondence distance) or a positive scale in mm");
  require_option(icp.max_iterations >= 1 && icp.max_iterations <= 1000, "fine.icp.max_iterations",
                 std::to_string(icp.max_iterations), "must lie in [1, 1000]");
  require_option(std::isfinite(icp.min_step_mm) && icp.min_step_mm >= 0, "fine.icp.min_step_mm",
                 value(icp.min_step_mm) + " mm", "must be >= 0 mm");
  require_option(std::isfinite(icp.relative_rmse_change) && icp.relative_rmse_change >= 0 &&
                     icp.relative_rmse_change < 1,
                 "fine.icp.relative_rmse_change", value(icp.relative_rmse_change), "must lie in [0, 1)");
  for (std::size_t i = 0; i < o.fine.level_distances_mm.size(); ++i) {
    const double d = o.fine.level_distances_mm[i];
    const std::string name = "fine.level_distances_mm[" + std::to_string(i) + "]";
    require_option(std::isfinite(d) && d > 0, name, value(d) + " mm", "must be a positive distance in mm");
  }
  require_option(o.fine.final_max_points >= 100, "fine.final_max_points", std::to_string(o.fine.final_max_points),
                 "must be at least 100");
  require_option(o.fine.intermediate_max_points >= 100, "fine.intermediate_max_points",
                 std::to_string(o.fine.intermediate_max_points), "must be at least 100");

  require_option(std::isfinite(o.gate.min_fitness) && o.gate.min_fitness >= 0 && o.gate.min_fitness <= 1,
                 "gate.min_fitness", value(o.gate.min_fitness), "must lie in [0, 1]");
  require_option(std::isfinite(o.gate.max_inlier_rmse_mm) && o.gate.max_inlier_rmse_mm > 0,
                 "gate.max_inlier_rmse_mm", value(o.gate.max_inlier_rmse_mm) + " mm", "must be a positive RMSE in mm");
}

void validate_icp(const IcpOptions& icp) {
  require_option(std::isfinite(icp.max_correspondence_distance_mm) && icp.max_correspondence_distance_mm > 0,
                 "icp.max_correspondence_distance_mm", value(icp.max_correspondence_distance_mm) + " mm",
                 "must be a positive distance in mm");
  require_option(std::isfinite(icp.kernel_scale_mm) && icp.kernel_scale_mm >= 0, "icp.kernel_scale_mm",
                 value(icp.kernel_scale_mm) + " mm", "must be 0 (adaptive) or a positive scale in mm");
  require_option(std::isfinite(icp.initial_kernel_scale_mm) && icp.initial_kernel_scale_mm >= 0,
                 "icp.initial_kernel_scale_mm", value(icp.initial_kernel_scale_mm) + " mm",
                 "must be 0 (the correspondence distance) or a positive scale in mm");
  require_option(icp.max_iterations >= 1 && icp.max_iterations <= 1000, "icp.max_iterations",
                 std::to_string(icp.max_iterations), "must lie in [1, 1000]");
  require_option(std::isfinite(icp.min_step_mm) && icp.min_step_mm >= 0, "icp.min_step_mm",
                 value(icp.min_step_mm) + " mm", "must be >= 0 mm");
  require_option(std::isfinite(icp.relative_rmse_change) && icp.relative_rmse_change >= 0 &&
                     icp.relative_rmse_change < 1,
                 "icp.relative_rmse_change", value(icp.relative_rmse_change), "must lie in [0, 1)");
}

}  // namespace deflash::registration
