#pragma once
// 6-axis arms from their published kinematics: forward kinematics and every closed-form inverse solution.
//
// Two families:
//   ur   Universal Robots, standard Denavit-Hartenberg (Universal Robots' support article "DH parameters for
//        calculations of kinematics and dynamics"): T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i),
//        alpha = [pi/2, 0, 0, pi/2, -pi/2, 0]. Offset wrist, 8 solutions (shoulder, wrist, elbow).
//   opw  industrial arms with an offset shoulder and a spherical wrist, the parameters a1, a2, b, c1..c4 of
//        Brandstoetter, Angerer, Hofbaur (2014), with a joint offset and sign per axis: internal angle
//        theta_i = sign_i * q_i - offset_i. 8 solutions (front/back, elbow up/down, wrist flip).
//
// Units: lengths in mm (the published metres times 1000), joint angles in radians (reports: degrees).
// Frames: the robot's base frame as the controller reports it (assumed: the DH / OPW base frame; see
// docs/process.md) and the flange frame (ABB tool0, UR tool flange at the end of the DH chain).
#include <array>
#include <string>
#include <vector>

#include <Eigen/Geometry>

namespace deflash::kinematics {

using Joints = std::array<double, 6>;  // radians, controller convention

enum class Family { ur, opw };

struct JointLimit {
  double min_rad = 0, max_rad = 0;
  double max_speed_rad_s = 0;
};

struct RobotModel {
  std::string name;            // e.g. "ur5e"
  Family family = Family::ur;
  // ur: DH d and a per joint, mm.
  std::array<double, 6> d_mm{}, a_mm{};
  // opw: mm.
  double a1 = 0, a2 = 0, b = 0, c1 = 0, c2 = 0, c3 = 0, c4 = 0;
  std::array<double, 6> offset_rad{};
  std::array<double, 6> sign{{1, 1, 1, 1, 1, 1}};
  std::array<JointLimit, 6> limits{};
};

// The built-in models by name: "ur5e", "ur10e", "irb4600-60-2.05". Throws Error naming the known ones.
RobotModel robot_model(const std::string& name);
std::vector<std::string> robot_model_names();

// Flange pose in the base frame (mm).
Eigen::Isometry3d forward(const RobotModel& model, const Joints& q);

struct IkSolution {
  Joints q{};          // each angle in (-pi, pi]; see nearest_within_limits for other turns
  int configuration = 0;  // 0..7: which branch (ur: 4*shoulder + 2*wrist + elbow; opw: 4*back + 2*elbow + flip)
};

// Every solution for a flange pose in the base frame (0 when out of reach), joint limits not applied. At a
// wrist singularity (joint 5 at 0 or pi) joint 6 is set to 0 and joint 4 takes the rest.
std::vector<IkSolution> inverse(const RobotModel& model, const Eigen::Isometry3d& T_base_to_flange);

// Distances to singular configurations, degrees (ur: wrist = q5 from 0/180, elbow = q3 from 0/180,
// shoulder = the half-angle between the two shoulder solutions; opw: wrist = theta5 from 0, elbow = the
// forearm from stretched / folded, shoulder = from the wrist centre on the axis of joint 1, as an angle
// seen from joint 2 over the upper arm length).
struct SingularityMargins {
  double wrist_deg = 0, elbow_deg = 0, shoulder_deg = 0;
  double min_deg() const;
};
SingularityMargins singularity_margins(const RobotModel& model, const Joints& q);

// The joint values equal to q modulo 2 pi, per joint, inside the limits and nearest to reference; false
// when some joint has no turn inside its limits.
bool nearest_within_limits(const RobotModel& model, const Joints& q, const Joints& reference, Joints& out);

// Margin to the nearest joint limit, degrees, and which joint (0-based).
double joint_limit_margin_deg(const RobotModel& model, const Joints& q, int* joint = nullptr);

}  // namespace deflash::kinematics
