// Spherical-wrist arms with an offset shoulder: the closed form of Brandstoetter, Angerer and Hofbaur,
// "An analytical solution of the inverse kinematics problem of industrial serial manipulators with an
// ortho-parallel basis and a spherical wrist" (2014). Forward kinematics independently, as a product of
// exponentials about the joint axes of the zero pose (everything upright, flange z up).
#include <algorithm>
#include <cmath>

#include "internal.hpp"

namespace deflash::kinematics {
namespace {


Joints internal_angles(const RobotModel& m, const Joints& q) {
  Joints t{};
  for (std::size_t i = 0; i < 6; ++i) t[i] = m.sign[i] * q[i] - m.offset_rad[i];
  return t;
}

}  // namespace

Eigen::Isometry3d opw_forward(const RobotModel& m, const Joints& q) {
  const Joints t = internal_angles(m, q);
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ(), y = Eigen::Vector3d::UnitY();
  const double x_wrist = m.a1 + m.a2, z_wrist = m.c1 + m.c2 + m.c3;
  Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
  M.translate(Eigen::Vector3d(x_wrist, m.b, z_wrist + m.c4));
  return about(Eigen::Vector3d::Zero(), z, t[0]) * about(Eigen::Vector3d(m.a1, m.b, m.c1), y, t[1]) *
         about(Eigen::Vector3d(m.a1, m.b, m.c1 + m.c2), y, t[2]) * about(Eigen::Vector3d(x_wrist, m.b, 0), z, t[3]) *
         about(Eigen::Vector3d(x_wrist, m.b, z_wrist), y, t[4]) * about(Eigen::Vector3d(x_wrist, m.b, 0), z, t[5]) * M;
}

std::vector<IkSolution> opw_inverse(const RobotModel& m, const Eigen::Isometry3d& T) {
  std::vector<IkSolution> out;
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d c = T.translation() - m.c4 * R.col(2);  // wrist centre
  const double radial2 = c.x() * c.x() + c.y() * c.y() - m.b * m.b;
  if (radial2 < 0) return out;
  const double nx1 = std::sqrt(radial2) - m.a1;
  const double t1_i = std::atan2(c.y(), c.x()) - std::atan2(m.b, nx1 + m.a1);
  const double t1_ii = std::atan2(c.y(), c.x()) + std::atan2(m.b, nx1 + m.a1) - kPi;
  const double h = c.z() - m.c1;
  const double s1_2 = nx1 * nx1 + h * h;
  const double back = nx1 + 2 * m.a1;
  const double s2_2 = back * back + h * h;
  const double k_2 = m.a2 * m.a2 + m.c3 * m.c3;
  const double s1 = std::sqrt(s1_2), s2 = std::sqrt(s2_2), k = std::sqrt(k_2);
  const double gamma = std::atan2(m.a2, m.c3);

  struct Arm {
    double t1, t2, t3;
    int configuration;
  };
  std::vector<Arm> arms;
  auto add_arm = [&](double t1, double s, double s_2, double lean, bool is_back) {
    const double cos2 = (s_2 + m.c2 * m.c2 - k_2) / (2 * s * m.c2);
    const double cos3 = (s_2 - m.c2 * m.c2 - k_2) / (2 * m.c2 * k);
    if (!(std::abs(cos2) <= 1 + 1e-9 && std::abs(cos3) <= 1 + 1e-9) || s == 0) return;
    const double a2 = std::acos(std::clamp(cos2, -1.0, 1.0)), a3 = std::acos(std::clamp(cos3, -1.0, 1.0));
    arms.push_back({t1, -a2 + lean, a3 - gamma, (is_back ? 4 : 0)});
    arms.push_back({t1, a2 + lean, -a3 - gamma, (is_back ? 4 : 0) + 2});
  };
  add_arm(t1_i, s1, s1_2, std::atan2(nx1, h), false);
  add_arm(t1_ii, s2, s2_2, -std::atan2(back, h), true);

  for (const Arm& arm : arms) {
    // The forearm's frame after joints 1-3 is Rz(t1) Ry(t2 + t3); the wrist is Rz(t4) Ry(t5) Rz(t6) in it
    // (the paper's expanded formulas are this ZYZ decomposition written out).
    const Eigen::Matrix3d R03 = (Eigen::AngleAxisd(arm.t1, Eigen::Vector3d::UnitZ()) *
                                 Eigen::AngleAxisd(arm.t2 + arm.t3, Eigen::Vector3d::UnitY()))
                                    .toRotationMatrix();
    const Eigen::Matrix3d M = R03.transpose() * R;
    const double c5 = std::clamp(M(2, 2), -1.0, 1.0);
    const double t5 = std::atan2(std::sqrt(std::max(0.0, 1 - c5 * c5)), c5);
    double t4 = 0, t6 = 0;
    if (std::sin(t5) > 1e-10) {
      t4 = std::atan2(M(1, 2), M(0, 2));
      t6 = std::atan2(M(2, 1), -M(2, 0));
    } else {
      // Wrist singular: joints 4 and 6 turn about the same axis; joint 6 at 0, joint 4 takes the rest.
      const Eigen::Matrix3d W = M * Eigen::AngleAxisd(-t5, Eigen::Vector3d::UnitY()).toRotationMatrix();
      t4 = std::atan2(W(1, 0), W(0, 0));
    }
    const double flips[2][3] = {{t4, t5, t6}, {t4 + kPi, -t5, t6 - kPi}};
    for (int flip = 0; flip < 2; ++flip) {
      const Joints theta = {arm.t1, arm.t2, arm.t3, flips[flip][0], flips[flip][1], flips[flip][2]};
      IkSolution s;
      for (std::size_t i = 0; i < 6; ++i) s.q[i] = wrap_angle((theta[i] + m.offset_rad[i]) * m.sign[i]);
      s.configuration = arm.configuration + flip;
      out.push_back(s);
    }
  }
  return out;
}

SingularityMargins opw_singularity_margins(const RobotModel& m, const Joints& q) {
  const Joints t = internal_angles(m, q);
  auto from_0_or_pi = [](double a) {
    const double w = std::abs(wrap_angle(a));
    return std::min(w, kPi - w) * 180 / kPi;
  };
  SingularityMargins s;
  s.wrist_deg = from_0_or_pi(t[4]);
  // Stretched or folded forearm: the angle at joint 3 between the upper arm and the line to the wrist.
  s.elbow_deg = from_0_or_pi(t[2] + std::atan2(m.a2, m.c3));
  const Eigen::Isometry3d T = opw_forward(m, q);
  const Eigen::Vector3d c = T.translation() - m.c4 * T.linear().col(2);
  s.shoulder_deg = std::atan2(std::hypot(c.x(), c.y()), m.c2) * 180 / kPi;
  return s;
}

}  // namespace deflash::kinematics
