#pragma once
// Scanner-to-robot calibration (hand-eye / cell calibration): where the scanner frame and the work object
// sit in the robot's base frame.
//
// Frames: T_a_to_b maps coordinates in frame a to frame b (p_b = T_a_to_b * p_a), 4x4 homogeneous,
// rotation + translation in mm, as everywhere in deflash (deflash/geometry/geometry.hpp).
//   scan:       the scanner's frame; the pipeline fits the grinding path in it;
//   base:       the robot's base frame (on an ABB controller: the world frame of wobj0 on a robot
//               standing at the world origin);
//   workobject: the user frame (uframe) of the wobjdata the program moves in; its object frame is identity.
//
// The YAML file (every key is known: a misspelt key is an error, not a silently ignored transform):
//   id: "cell-3 2026-11-02"            # required free text; written into every program header
//   T_scan_to_base: [16 numbers]       # required; row-major 4x4, translation in mm
//   T_workobject_to_base: [16 numbers] # optional, default identity
//   robot: ur5e                        # optional: the arm (ur5e, ur10e, irb4600-60-2.05); with it,
//                                      #   deflash run plans the process, checks reach and writes the program
//   tool:                              # with robot: required
//     T_flange_to_tcp: [16 numbers]    #   the TCP (wheel contact point, z into the part) in the flange frame, mm
//     wheel_radius_mm: 25              #   > 0
//     mass_kg: 3                       #   optional, > 0 (default 3)
//   fixture:                           # optional: a box the part sits on (collision-checked)
//     T_fixture_to_base: [16 numbers]  #   the box's centre frame in the base frame, mm
//     size_mm: [x, y, z]               #   > 0
// The robot base pose in the scanner frame is inverse(T_scan_to_base).
#include <filesystem>
#include <optional>
#include <string>

#include <Eigen/Core>

namespace deflash::robot {

struct CellTool {
  Eigen::Matrix4d T_flange_to_tcp = Eigen::Matrix4d::Identity();  // TCP frame in the flange frame, mm
  double wheel_radius_mm = 25;
  double mass_kg = 3;
};

struct Fixture {
  Eigen::Matrix4d T_fixture_to_base = Eigen::Matrix4d::Identity();  // box centre frame -> base frame, mm
  Eigen::Vector3d size_mm = Eigen::Vector3d::Zero();
};

struct Calibration {
  std::string id;                                                   // e.g. "cell-3 2026-11-02"
  Eigen::Matrix4d T_scan_to_base = Eigen::Matrix4d::Identity();     // scanner frame -> robot base frame, mm
  Eigen::Matrix4d T_workobject_to_base = Eigen::Matrix4d::Identity();  // work object frame -> base frame, mm
  std::string robot_model;            // empty: no robot named (only the plain RAPID module is written)
  CellTool tool;                      // meaningful with robot_model
  std::optional<Fixture> fixture;
};

// Largest |R^T R - I| entry (and |det R - 1|) accepted for the rotation part of a rigid transform. Tight
// enough that a transform printed with too few digits is caught instead of shearing the path.
constexpr double kRigidTolerance = 1e-6;

// Throws Error naming `what` unless T is rigid: finite, rotation part orthonormal with determinant +1
// (within kRigidTolerance) and last row exactly 0 0 0 1.
void check_rigid_transform(const Eigen::Matrix4d& T, const std::string& what);

// Throws Error naming `what` and the key when a transform of the calibration is not rigid.
void check(const Calibration& calibration, const std::string& what);

// Parses the YAML text above; errors name source_name (e.g. the file) and the key.
Calibration parse_calibration(const std::string& yaml_text, const std::string& source_name);
// Reads and parses a calibration file; errors name the file and the key.
Calibration load_calibration(const std::filesystem::path& yaml_file);

// The transform that takes path poses from the scan frame into the work object the program moves in:
// inverse(T_workobject_to_base) * T_scan_to_base. With the default identity work object: T_scan_to_base.
Eigen::Matrix4d T_scan_to_workobject(const Calibration& calibration);

}  // namespace deflash::robot
