#pragma once
// Per-family forward and inverse kinematics behind robot_model.hpp.
#include <array>
#include <cmath>

#include <Eigen/Geometry>

#include "deflash/kinematics/robot_model.hpp"

namespace deflash::kinematics {

constexpr double kPi = 3.14159265358979323846;

// Into (-pi, pi].
inline double wrap_angle(double a) {
  a = std::remainder(a, 2 * kPi);
  return a <= -kPi ? a + 2 * kPi : a;
}

// The UR arms' DH twists (alpha_i), rad: the same for every UR model; lengths come from the model.
constexpr std::array<double, 6> kUrAlpha = {kPi / 2, 0, 0, kPi / 2, -kPi / 2, 0};

// Standard DH link transform: Rz(theta) Tz(d) Tx(a) Rx(alpha).
inline Eigen::Isometry3d dh(double theta, double d, double a, double alpha) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.rotate(Eigen::AngleAxisd(theta, Eigen::Vector3d::UnitZ()));
  T.translate(Eigen::Vector3d(a, 0, d));
  T.rotate(Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()));
  return T;
}

// Rotation by angle about the axis through point (direction unit).
inline Eigen::Isometry3d about(const Eigen::Vector3d& point, const Eigen::Vector3d& direction, double angle) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translate(point);
  T.rotate(Eigen::AngleAxisd(angle, direction));
  T.translate(-point);
  return T;
}

Eigen::Isometry3d ur_forward(const RobotModel& model, const Joints& q);
std::vector<IkSolution> ur_inverse(const RobotModel& model, const Eigen::Isometry3d& T);
SingularityMargins ur_singularity_margins(const RobotModel& model, const Joints& q);

Eigen::Isometry3d opw_forward(const RobotModel& model, const Joints& q);
std::vector<IkSolution> opw_inverse(const RobotModel& model, const Eigen::Isometry3d& T);
SingularityMargins opw_singularity_margins(const RobotModel& model, const Joints& q);

}  // namespace deflash::kinematics
