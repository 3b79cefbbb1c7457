#pragma once
// Per-family forward and inverse kinematics behind robot_model.hpp.
#include <cmath>

#include "deflash/kinematics/robot_model.hpp"

namespace deflash::kinematics {

constexpr double kPi = 3.14159265358979323846;

// Into (-pi, pi].
inline double wrap_angle(double a) {
  a = std::remainder(a, 2 * kPi);
  return a <= -kPi ? a + 2 * kPi : a;
}

Eigen::Isometry3d ur_forward(const RobotModel& model, const Joints& q);
std::vector<IkSolution> ur_inverse(const RobotModel& model, const Eigen::Isometry3d& T);
SingularityMargins ur_singularity_margins(const RobotModel& model, const Joints& q);

Eigen::Isometry3d opw_forward(const RobotModel& model, const Joints& q);
std::vector<IkSolution> opw_inverse(const RobotModel& model, const Eigen::Isometry3d& T);
SingularityMargins opw_singularity_margins(const RobotModel& model, const Joints& q);

}  // namespace deflash::kinematics
