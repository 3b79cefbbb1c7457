#include <algorithm>
#include <cmath>

#include "deflash/core/error.hpp"
#include "deflash/kinematics/robot_model.hpp"
#include "internal.hpp"

namespace deflash::kinematics {
namespace {

constexpr double kDeg = kPi / 180;

JointLimit deg(double lo, double hi, double speed_deg_s) { return {lo * kDeg, hi * kDeg, speed_deg_s * kDeg}; }

RobotModel ur(const std::string& name, double d1, double a2, double a3, double d4, double d5, double d6,
              double base_speed_deg_s) {
  RobotModel m;
  m.name = name;
  m.family = Family::ur;
  m.d_mm = {d1, 0, 0, d4, d5, d6};
  m.a_mm = {0, a2, a3, 0, 0, 0};
  // Software limits +-360 deg, the elbow +-180 deg (it meets the upper arm beyond, as in Universal
  // Robots' own ROS description). Speeds from the datasheets: UR5e 180 deg/s on every joint; UR10e
  // 120 deg/s on base and shoulder, 180 deg/s on the others.
  m.limits = {deg(-360, 360, base_speed_deg_s), deg(-360, 360, base_speed_deg_s), deg(-180, 180, 180),
              deg(-360, 360, 180), deg(-360, 360, 180), deg(-360, 360, 180)};
  return m;
}

}  // namespace

std::vector<std::string> robot_model_names() { return {"ur5e", "ur10e", "irb4600-60-2.05", "kr6-r700-sixx"}; }

RobotModel robot_model(const std::string& name) {
  // DH figures in mm from Universal Robots' support article (metres there).
  if (name == "ur5e") return ur(name, 162.5, -425, -392.2, 133.3, 99.7, 99.6, 180);
  if (name == "ur10e") return ur(name, 180.7, -612.7, -571.55, 174.15, 119.85, 116.55, 120);
  if (name == "irb4600-60-2.05") {
    // OPW parameters as in the ROS-Industrial ABB support package; they agree with the datasheet's
    // 2.05 m reach to the wrist centre (175 + 900 + sqrt(960^2 + 175^2) = 2051 mm). Joint 3's zero is the
    // forearm horizontal (theta3 = q3 + 90 deg). Limits and speeds from the product specification.
    RobotModel m;
    m.name = name;
    m.family = Family::opw;
    m.a1 = 175;
    m.a2 = -175;
    m.b = 0;
    m.c1 = 495;
    m.c2 = 900;
    m.c3 = 960;
    m.c4 = 135;
    m.offset_rad = {0, 0, -kPi / 2, 0, 0, 0};
    m.limits = {deg(-180, 180, 175), deg(-90, 150, 175), deg(-180, 75, 175),
                deg(-400, 400, 250), deg(-125, 120, 250), deg(-400, 400, 360)};
    return m;
  }
  if (name == "kr6-r700-sixx") {
    // OPW parameters as in the opw_kinematics examples (KUKA KR 6 R700 sixx); they agree with the
    // datasheet's 706.7 mm reach (25 + 315 + sqrt(365^2 + 35^2)). KUKA counts A1, A4, A6 the other way
    // round and A2 from the upper arm horizontal (A2 = -90 deg: upright). Limits and speeds from the
    // datasheet as I remember it: NOT verified against KUKA's current specification (docs/process.md).
    RobotModel m;
    m.name = name;
    m.family = Family::opw;
    m.a1 = 25;
    m.a2 = -35;
    m.b = 0;
    m.c1 = 400;
    m.c2 = 315;
    m.c3 = 365;
    m.c4 = 80;
    m.offset_rad = {0, -kPi / 2, 0, 0, 0, 0};
    m.sign = {-1, 1, 1, -1, 1, -1};
    m.limits = {deg(-170, 170, 360), deg(-190, 45, 300), deg(-120, 156, 360),
                deg(-185, 185, 381), deg(-120, 120, 388), deg(-350, 350, 615)};
    return m;
  }
  std::string known;
  for (const std::string& n : robot_model_names()) known += (known.empty() ? "" : ", ") + n;
  throw Error("robot model '" + name + "' is not known (known: " + known + ")");
}

Eigen::Isometry3d forward(const RobotModel& model, const Joints& q) {
  return model.family == Family::ur ? ur_forward(model, q) : opw_forward(model, q);
}

std::vector<IkSolution> inverse(const RobotModel& model, const Eigen::Isometry3d& T) {
  return model.family == Family::ur ? ur_inverse(model, T) : opw_inverse(model, T);
}

double SingularityMargins::min_deg() const { return std::min({wrist_deg, elbow_deg, shoulder_deg}); }

bool nearest_within_limits(const RobotModel& model, const Joints& q, const Joints& reference, Joints& out) {
  for (std::size_t j = 0; j < 6; ++j) {
    const JointLimit& lim = model.limits[j];
    // q + 2 pi k nearest to the reference, then the nearest turn inside the limits.
    double best = 0;
    bool found = false;
    const double k0 = std::round((reference[j] - q[j]) / (2 * kPi));
    for (int dk = -3; dk <= 3; ++dk) {
      const double v = q[j] + (k0 + dk) * 2 * kPi;
      if (v < lim.min_rad - 1e-12 || v > lim.max_rad + 1e-12) continue;
      if (!found || std::abs(v - reference[j]) < std::abs(best - reference[j])) best = v;
      found = true;
    }
    if (!found) return false;
    out[j] = best;
  }
  return true;
}

double joint_limit_margin_deg(const RobotModel& model, const Joints& q, int* joint) {
  double best = 1e300;
  for (std::size_t j = 0; j < 6; ++j) {
    const double m = std::min(q[j] - model.limits[j].min_rad, model.limits[j].max_rad - q[j]) / kDeg;
    if (m < best) {
      best = m;
      if (joint) *joint = int(j);
    }
  }
  return best;
}

SingularityMargins singularity_margins(const RobotModel& model, const Joints& q) {
  return model.family == Family::ur ? ur_singularity_margins(model, q) : opw_singularity_margins(model, q);
}

}  // namespace deflash::kinematics
