#pragma once
// Polishing passes over each raised feature: the feature is taken down in layers, each a pass along its
// centerline on the fitted surface, with the tool axis along the surface normal.
//
// Pass k of n (n = ceil(max height / max_depth_per_pass_mm)) runs with the tool's contact point
// max_height x (1 - k / n) above the surface, so the last one runs on the surface itself. Tool frame at a
// waypoint (as robot::Pose gives it): z_tool = -surface normal (into the part), x_tool along the
// centerline (increasing arc length), y_tool = z_tool x x_tool. Contact force and feed per pass: the
// roughing values, the last pass the finishing ones.
//
// Frames and units: scan frame, mm, N, mm/s. robot-gateway turns the poses into a program like any path.
#include <vector>

#include "deflash/robot/tool_path.hpp"
#include "deflash/seams/features.hpp"
#include "deflash/seams/surfaces.hpp"

namespace deflash::seams {

struct PolishingOptions {
  double max_depth_per_pass_mm = 0.4;
  double waypoint_spacing_mm = 1.0;
  double contact_force_n = 20;        // roughing passes
  double feed_mm_s = 10;
  double finish_contact_force_n = 10; // the last pass
  double finish_feed_mm_s = 6;
  double run_out_mm = 3;              // the passes start and end this far beyond the feature's ends
};

void validate(const PolishingOptions& options);

struct PolishingPass {
  int feature_id = 0;
  int pass = 0;                        // 1..passes
  int passes = 0;
  double tool_height_mm = 0;           // contact point above the fitted surface
  double depth_mm = 0;                 // material this pass takes off (nominal)
  double contact_force_n = 0;
  double feed_mm_s = 0;
  std::vector<robot::Pose> waypoints_scan;
};

// One set of passes per feature, in feature order; none for a feature with no region surface under it
// (nothing to run the passes on). Throws Error for invalid options.
std::vector<PolishingPass> plan_polishing(const std::vector<Feature>& features, const std::vector<Region>& regions,
                                          const PolishingOptions& options = {});

}  // namespace deflash::seams
