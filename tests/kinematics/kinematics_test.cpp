// Forward and inverse kinematics of every built-in model: known poses from the published geometry, round
// trips over many joint vectors (every solution reproduces the pose, one of them is the joints we started
// from), near and at singularities, and poses out of reach.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "deflash/core/error.hpp"
#include "deflash/kinematics/robot_model.hpp"

namespace deflash::kinematics {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

double pose_error_mm(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  // Position difference plus the rotation difference as the distance it moves a point 1000 mm away.
  const double angle = Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
  return (a.translation() - b.translation()).norm() + 1000 * std::abs(angle);
}

double joint_distance(const Joints& a, const Joints& b) {
  double worst = 0;
  for (std::size_t j = 0; j < 6; ++j) worst = std::max(worst, std::abs(std::remainder(a[j] - b[j], 2 * kPi)));
  return worst;
}

// Every solution reaches the pose; one of them is q (modulo full turns). Returns the solution count.
std::size_t expect_round_trip(const RobotModel& m, const Joints& q, double tolerance_mm = 1e-6) {
  const Eigen::Isometry3d T = forward(m, q);
  const auto solutions = inverse(m, T);
  double nearest = 1e9;
  for (const IkSolution& s : solutions) {
    EXPECT_LT(pose_error_mm(forward(m, s.q), T), tolerance_mm) << m.name << " configuration " << s.configuration;
    nearest = std::min(nearest, joint_distance(s.q, q));
  }
  EXPECT_LT(nearest, 1e-6) << m.name << ": the starting joints are not among the " << solutions.size() << " solutions";
  return solutions.size();
}

TEST(Kinematics, KnownZeroPoses) {
  // UR5e, all joints 0: the arm stretched along x: (a2 + a3, -(d4 + d6), d1 - d5).
  const Eigen::Isometry3d ur5e = forward(robot_model("ur5e"), Joints{});
  EXPECT_NEAR((ur5e.translation() - Eigen::Vector3d(-817.2, -232.9, 62.8)).norm(), 0, 1e-9);
  // Its flange z points along -y of the base.
  EXPECT_NEAR(ur5e.linear().col(2).dot(-Eigen::Vector3d::UnitY()), 1, 1e-12);
  const Eigen::Isometry3d ur10e = forward(robot_model("ur10e"), Joints{});
  EXPECT_NEAR((ur10e.translation() - Eigen::Vector3d(-1184.25, -290.7, 60.85)).norm(), 0, 1e-9);
  // IRB 4600-60/2.05 at its calibration position: tool0 at x = 175 + 960 + 135, z = 495 + 900 + 175,
  // pointing forward (z_tool0 along x_base, x_tool0 down: quaternion [0.7071, 0, 0.7071, 0]).
  const Eigen::Isometry3d irb = forward(robot_model("irb4600-60-2.05"), Joints{});
  EXPECT_NEAR((irb.translation() - Eigen::Vector3d(1270, 0, 1570)).norm(), 0, 1e-9);
  const Eigen::Quaterniond q(irb.linear());
  EXPECT_NEAR(std::abs(q.w()), std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(std::abs(q.y()), std::sqrt(0.5), 1e-12);
  // IRB 4600 joint 2 at +90 deg turns the whole arm forward about joint 2 (x 175, z 495): tool0, 1095 mm
  // out and 1075 mm up from there, goes to 1075 mm out and 1095 mm down, pointing down.
  Joints j2{};
  j2[1] = kPi / 2;
  const Eigen::Isometry3d reached = forward(robot_model("irb4600-60-2.05"), j2);
  EXPECT_NEAR((reached.translation() - Eigen::Vector3d(175 + 1075, 0, 495 - 1095)).norm(), 0, 1e-9);
  EXPECT_NEAR(reached.linear().col(2).z(), -1, 1e-12);
}

TEST(Kinematics, KukaKr6R700MechanicalZeroAndHome) {
  // A2 = -90 deg is the upper arm upright (OPW zero); A3 = +90 deg then lays the forearm horizontal, forward:
  // the flange at x = a1 + c3 + c4 = 470, z = c1 + c2 - a2 = 750 mm.
  const RobotModel m = robot_model("kr6-r700-sixx");
  const Eigen::Isometry3d home = forward(m, Joints{0, -kPi / 2, kPi / 2, 0, 0, 0});
  EXPECT_NEAR((home.translation() - Eigen::Vector3d(470, 0, 750)).norm(), 0, 1e-9);
  // A1 positive turns the arm clockwise seen from above (KUKA's sense): towards -y.
  const Eigen::Isometry3d turned = forward(m, Joints{kPi / 2, -kPi / 2, kPi / 2, 0, 0, 0});
  EXPECT_NEAR((turned.translation() - Eigen::Vector3d(0, -470, 750)).norm(), 0, 1e-9);
}

TEST(Kinematics, UnknownModelIsNamed) {
  try {
    robot_model("ur3");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("ur3"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("irb4600-60-2.05"), std::string::npos);
  }
}

TEST(Kinematics, RoundTripsGiveEightSolutionsForEveryModel) {
  std::mt19937 rng(16);
  for (const std::string& name : robot_model_names()) {
    const RobotModel m = robot_model(name);
    std::size_t eight = 0, trials = 150;
    for (std::size_t t = 0; t < trials; ++t) {
      Joints q{};
      for (std::size_t j = 0; j < 6; ++j) {
        std::uniform_real_distribution<double> u(std::max(m.limits[j].min_rad, -kPi), std::min(m.limits[j].max_rad, kPi));
        q[j] = u(rng);
      }
      const auto count = expect_round_trip(m, q);
      EXPECT_LE(count, 8u);
      if (count == 8) ++eight;
    }
    // A generic pose has all 8; some random ones fall where a branch (behind the robot, say) cannot reach.
    EXPECT_GT(eight, trials / 3) << name;
    // Solutions are distinct configurations.
    const auto solutions = inverse(m, forward(m, Joints{0.3, -0.9, 1.1, -0.4, 0.8, 0.2}));
    std::vector<int> seen;
    for (const IkSolution& s : solutions) {
      EXPECT_EQ(std::count(seen.begin(), seen.end(), s.configuration), 0) << name;
      seen.push_back(s.configuration);
    }
  }
}

TEST(Kinematics, RoundTripsNearAndAtSingularities) {
  for (const std::string& name : robot_model_names()) {
    const RobotModel m = robot_model(name);
    const double wrist_zero = m.family == Family::ur ? 0 : 0;  // q5 = 0 is singular for both families
    for (double q5 : {wrist_zero, 1e-9, 1e-6, 1e-3, -1e-6}) {
      const Joints q = {0.4, -0.7, 0.9, 0.3, q5, -0.5};
      const Eigen::Isometry3d T = forward(m, q);
      const auto solutions = inverse(m, T);
      ASSERT_FALSE(solutions.empty()) << name << " q5 = " << q5;
      for (const IkSolution& s : solutions)
        EXPECT_LT(pose_error_mm(forward(m, s.q), T), 1e-4) << name << " q5 = " << q5 << " configuration " << s.configuration;
      EXPECT_LT(singularity_margins(m, q).wrist_deg, 0.1) << name;
    }
    // Elbow nearly stretched (UR: q3 = 0; OPW: the forearm in line with the upper arm).
    const double stretched = m.family == Family::ur ? 0 : -std::atan2(m.a2, m.c3) + m.offset_rad[2];
    for (double e : {1e-5, 1e-3}) {
      const Joints q = {0.2, -0.4, stretched + e, 0.6, 0.7, 0.1};
      expect_round_trip(m, q, 1e-3);
      EXPECT_LT(singularity_margins(m, q).elbow_deg, 0.1) << name;
    }
  }
}

TEST(Kinematics, PosesOutOfReachHaveNoSolution) {
  for (const std::string& name : robot_model_names()) {
    const RobotModel m = robot_model(name);
    Eigen::Isometry3d far = Eigen::Isometry3d::Identity();
    far.translation() = Eigen::Vector3d(3000, 500, 400);
    EXPECT_TRUE(inverse(m, far).empty()) << name;
  }
  // UR: a wrist centre inside the cylinder of radius d4 about joint 1's axis cannot be served.
  const RobotModel ur5e = robot_model("ur5e");
  Eigen::Isometry3d inside = Eigen::Isometry3d::Identity();
  inside.translation() = Eigen::Vector3d(20, 30, 400 + ur5e.d_mm[5]);  // flange z up: wrist centre 400 mm up the axis
  EXPECT_TRUE(inverse(ur5e, inside).empty());
}

TEST(Kinematics, NearestTurnsInsideTheLimits) {
  const RobotModel ur5e = robot_model("ur5e");
  Joints out{};
  // Joint 1 at 170 deg seen from a reference at -300 deg: -190 deg is the same angle and nearer.
  ASSERT_TRUE(nearest_within_limits(ur5e, Joints{170 * kDeg, 0, 0, 0, 0, 0}, Joints{-300 * kDeg, 0, 0, 0, 0, 0}, out));
  EXPECT_NEAR(out[0], -190 * kDeg, 1e-12);
  const RobotModel irb = robot_model("irb4600-60-2.05");
  // Joint 5 at 122 deg: beyond +120, and -238 deg is beyond -125: no turn fits.
  EXPECT_FALSE(nearest_within_limits(irb, Joints{0, 0, 0, 0, 122 * kDeg, 0}, Joints{}, out));
  int joint = -1;
  EXPECT_NEAR(joint_limit_margin_deg(irb, Joints{0, 0, 0, 0, 115 * kDeg, 0}, &joint), 5, 1e-9);
  EXPECT_EQ(joint, 4);
}

}  // namespace
}  // namespace deflash::kinematics
