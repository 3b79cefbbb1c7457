// Universal Robots: standard DH forward kinematics and the closed-form inverse (the derivation in
// docs/process.md; the same result as Hawkins, "Analytic inverse kinematics for the Universal Robots
// UR-5/UR-10 arms", 2013).
#include <algorithm>
#include <cmath>

#include "internal.hpp"

namespace deflash::kinematics {
namespace {



}  // namespace

Eigen::Isometry3d ur_forward(const RobotModel& m, const Joints& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (std::size_t i = 0; i < 6; ++i) T = T * dh(q[i], m.d_mm[i], m.a_mm[i], kUrAlpha[i]);
  return T;
}

std::vector<IkSolution> ur_inverse(const RobotModel& m, const Eigen::Isometry3d& T06) {
  const double d1 = m.d_mm[0], a2 = m.a_mm[1], a3 = m.a_mm[2], d4 = m.d_mm[3], d5 = m.d_mm[4], d6 = m.d_mm[5];
  std::vector<IkSolution> out;
  const Eigen::Matrix3d R = T06.linear();
  const Eigen::Vector3d p05 = T06.translation() - d6 * R.col(2);
  const double r = std::hypot(p05.x(), p05.y());
  if (r < std::abs(d4) * (1 + 1e-12)) return out;  // inside the cylinder joint 1 cannot serve
  const double phi = std::atan2(p05.y(), p05.x());
  const double alpha = std::asin(d4 / r);
  // Joint 1: frame 5's origin lies d4 along joint 2's axis from the plane through joint 1's axis.
  const double theta1[2] = {phi + alpha, phi + kPi - alpha};
  for (int shoulder = 0; shoulder < 2; ++shoulder) {
    const double t1 = theta1[shoulder];
    const Eigen::Isometry3d T16 = dh(t1, d1, 0, kUrAlpha[0]).inverse() * T06;
    // In frame 1: R16 = Rz(q2 + q3 + q4) Ry(-q5) Rz(q6).
    const Eigen::Matrix3d R16 = T16.linear();
    const double c5 = std::clamp(R16(2, 2), -1.0, 1.0);
    for (int wrist = 0; wrist < 2; ++wrist) {
      const double s5 = (wrist == 0 ? 1 : -1) * std::sqrt(std::max(0.0, 1 - c5 * c5));
      const double t5 = std::atan2(s5, c5);
      double t6 = 0, t234 = 0;
      if (std::abs(s5) > 1e-10) {
        t6 = std::atan2(-R16(2, 1) / s5, R16(2, 0) / s5);
        t234 = std::atan2(-R16(1, 2) / s5, -R16(0, 2) / s5);
      } else {
        // Wrist singular: joints 4 and 6 turn about the same axis; joint 6 at 0, joint 4 takes the rest.
        const Eigen::Matrix3d M = R16 * Eigen::AngleAxisd(-t6, Eigen::Vector3d::UnitZ()).toRotationMatrix() *
                                  Eigen::AngleAxisd(t5, Eigen::Vector3d::UnitY()).toRotationMatrix();
        t234 = std::atan2(M(1, 0), M(0, 0));
      }
      const Eigen::Vector3d p15 = T16.translation() - d6 * R16.col(2);
      const Eigen::Vector3d p14 = p15 - d5 * Eigen::Vector3d(std::sin(t234), -std::cos(t234), 0);
      const double x = p14.x(), y = p14.y();
      double c3 = (x * x + y * y - a2 * a2 - a3 * a3) / (2 * a2 * a3);
      if (std::abs(c3) > 1 + 1e-9) continue;  // the planar arm cannot stretch that far
      c3 = std::clamp(c3, -1.0, 1.0);
      for (int elbow = 0; elbow < 2; ++elbow) {
        const double t3 = (elbow == 0 ? 1 : -1) * std::acos(c3);
        const double t2 = std::atan2(y, x) - std::atan2(a3 * std::sin(t3), a2 + a3 * std::cos(t3));
        const double t4 = t234 - t2 - t3;
        IkSolution s;
        s.q = {wrap_angle(t1), wrap_angle(t2), wrap_angle(t3), wrap_angle(t4), wrap_angle(t5), wrap_angle(t6)};
        s.configuration = 4 * shoulder + 2 * wrist + elbow;
        out.push_back(s);
      }
    }
  }
  return out;
}

SingularityMargins ur_singularity_margins(const RobotModel& m, const Joints& q) {
  auto from_0_or_pi = [](double a) {
    const double w = std::abs(wrap_angle(a));
    return std::min(w, kPi - w) * 180 / kPi;
  };
  SingularityMargins s;
  s.wrist_deg = from_0_or_pi(q[4]);
  s.elbow_deg = from_0_or_pi(q[2]);
  const Eigen::Isometry3d T = ur_forward(m, q);
  const Eigen::Vector3d p05 = T.translation() - m.d_mm[5] * T.linear().col(2);
  const double r = std::hypot(p05.x(), p05.y());
  s.shoulder_deg = r <= std::abs(m.d_mm[3]) ? 0 : std::acos(std::abs(m.d_mm[3]) / r) * 180 / kPi;
  return s;
}

}  // namespace deflash::kinematics
