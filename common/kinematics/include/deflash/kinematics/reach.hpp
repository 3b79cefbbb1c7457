#pragma once
// Can the robot move through a job, before anything moves? Every pose gets an inverse-kinematics solution
// inside the joint limits, away from singularities, and each segment (a pass, an approach, a traverse)
// stays in one configuration with small joint steps from pose to pose: a configuration change mid-pass
// is refused, not smoothed over.
//
// Per segment the configurations (0..7, robot_model.hpp) are tried: the previous segment's first, then
// the others; the first segment takes the configuration with the largest smallest margin. Joint values
// are chosen among the turns inside the limits nearest to the previous pose (the first pose of the job:
// nearest to the reference posture, default all zero). Segments follow one another (an approach ends where
// its pass starts): each segment's first pose must also be a small step from the previous segment's last,
// so the whole job is one continuous joint-space path, and a change of configuration anywhere is refused.
// When a joint with more than a full turn of range runs into its limit, the check is repeated with that
// joint starting a turn higher or lower (a loop winds the wrist by a full turn), up to three times.
//
// Units: mm for poses (flange in the base frame), degrees for margins and steps.
#include <cstddef>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "deflash/kinematics/robot_model.hpp"

namespace deflash::kinematics {

struct ReachOptions {
  double min_joint_limit_margin_deg = 1;   // every joint at least this far from its limits
  double min_singularity_margin_deg = 5;   // wrist and elbow (SingularityMargins)
  double min_shoulder_margin_deg = 2;      // shoulder (SingularityMargins)
  double max_joint_step_deg = 30;          // most any joint may turn between consecutive poses (a flip turns ~180)
  Joints reference{};                      // posture the first pose's joint turns are chosen near, rad
  unsigned allowed_configurations = 0xFF;  // bit c: configuration c may be used (e.g. elbow up only)
};

// Throws Error naming the option when a value is out of range.
void validate(const ReachOptions& options, const std::string& what = "robot.reach");

struct ReachSegment {
  std::string label;                              // e.g. "span 1 pass 2 contact": goes into the reason
  std::vector<Eigen::Isometry3d> T_base_to_flange;  // mm
};

struct ReachResult {
  bool ok = false;
  double min_margin_deg = 0;          // smallest joint-limit or singularity margin over every pose checked
  std::string reason;                 // empty when ok; names the segment, the pose, the joint and the limit
  std::size_t failed_segment = 0, failed_pose = 0;  // when !ok: where (pose index within the segment)
  int failed_joint = -1;              // 0-based; -1 when no single joint is to blame (out of reach)
  std::vector<int> configuration;     // per segment checked
  std::vector<std::vector<Joints>> joints;          // per segment, per pose (rad)
  std::vector<std::vector<double>> margin_deg;      // per segment, per pose: min(joint limit, singularity)
};

ReachResult check_reach(const RobotModel& model, const std::vector<ReachSegment>& segments,
                        const ReachOptions& options = {});

}  // namespace deflash::kinematics
