// The reach check: a line well inside the workspace passes in one configuration; a line that leaves the
// workspace, one that needs a joint beyond its limit, and one through the wrist singularity (which would
// flip joints 4 and 6 mid-pass) are refused, naming the pose and the joint.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "deflash/core/error.hpp"
#include "deflash/kinematics/reach.hpp"

namespace deflash::kinematics {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180;

// Flange poses along a straight line at 2 mm, tool pointing down (flange z = -z_base).
ReachSegment line(const Eigen::Vector3d& from, const Eigen::Vector3d& to, const std::string& label) {
  ReachSegment s;
  s.label = label;
  const auto n = std::size_t(std::ceil((to - from).norm() / 2));
  for (std::size_t i = 0; i <= n; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitX()).toRotationMatrix();
    T.translation() = from + (to - from) * double(i) / double(n);
    s.T_base_to_flange.push_back(T);
  }
  return s;
}

// Poses the robot passes through when its joints move linearly from a to b.
ReachSegment joint_line(const RobotModel& m, const Joints& a, const Joints& b, std::size_t steps) {
  ReachSegment s;
  s.label = "pass";
  for (std::size_t i = 0; i <= steps; ++i) {
    Joints q{};
    for (std::size_t j = 0; j < 6; ++j) q[j] = a[j] + (b[j] - a[j]) * double(i) / double(steps);
    s.T_base_to_flange.push_back(forward(m, q));
  }
  return s;
}

TEST(Reach, ALineInsideTheWorkspaceIsReachedInOneConfiguration) {
  const RobotModel m = robot_model("ur5e");
  const ReachResult r = check_reach(m, {line({-500, -150, 200}, {-300, 150, 200}, "pass 1"),
                                        line({-300, 150, 200}, {-300, 150, 300}, "retract")});
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_GT(r.min_margin_deg, 5);
  ASSERT_EQ(r.joints.size(), 2u);
  EXPECT_EQ(r.configuration[0], r.configuration[1]);
  // Continuous: small steps, and every joint vector reproduces its pose.
  const auto& js = r.joints[0];
  for (std::size_t i = 1; i < js.size(); ++i)
    for (std::size_t j = 0; j < 6; ++j) EXPECT_LT(std::abs(js[i][j] - js[i - 1][j]), 3 * kDeg);
  EXPECT_LT((forward(m, js.back()).translation() - Eigen::Vector3d(-300, 150, 200)).norm(), 1e-6);
}

TEST(Reach, ALineLeavingTheWorkspaceIsRefusedAtTheFirstPoseOutside) {
  const RobotModel m = robot_model("ur5e");
  // Along x at y = -150, z = 200 out to 1200 mm: the UR5e's reach (about 850 mm to the wrist) ends on the way.
  // With the default margins the elbow's stretched singularity stops it first, just before the edge.
  const ReachResult stretched = check_reach(m, {line({-400, -150, 200}, {-1200, -150, 200}, "span 1 pass 1 contact")});
  ASSERT_FALSE(stretched.ok);
  EXPECT_NE(stretched.reason.find("elbow singularity"), std::string::npos) << stretched.reason;
  EXPECT_EQ(stretched.failed_joint, 2);
  ReachOptions o;
  o.min_singularity_margin_deg = 0;
  o.min_shoulder_margin_deg = 0;
  const ReachResult r = check_reach(m, {line({-400, -150, 200}, {-1200, -150, 200}, "span 1 pass 1 contact")}, o);
  ASSERT_FALSE(r.ok);
  EXPECT_GT(r.failed_pose, stretched.failed_pose);
  EXPECT_NE(r.reason.find("span 1 pass 1 contact"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("out of reach"), std::string::npos) << r.reason;
  // The failing pose is the first whose wrist centre (flange + 99.6 mm up) is beyond the planar arm's reach.
  const ReachSegment s = line({-400, -150, 200}, {-1200, -150, 200}, "");
  EXPECT_TRUE(inverse(m, s.T_base_to_flange[r.failed_pose]).empty());
  EXPECT_FALSE(inverse(m, s.T_base_to_flange[r.failed_pose - 1]).empty());
}

TEST(Reach, AJointBeyondItsLimitIsNamed) {
  const RobotModel m = robot_model("irb4600-60-2.05");
  ReachOptions o;
  o.min_joint_limit_margin_deg = 10;
  // Joint 5 at 118 deg: 2 deg from +120; its wrist-flipped twin has -118 deg, 7 deg from -125.
  const Joints q = {0.1, 0.3, -0.2, 0.5, 118 * kDeg, 0.2};
  ReachSegment s;
  s.label = "span 2 pass 1 contact";
  s.T_base_to_flange = {forward(m, q)};
  const ReachResult r = check_reach(m, {s}, o);
  ASSERT_FALSE(r.ok);
  EXPECT_EQ(r.failed_joint, 4) << r.reason;
  EXPECT_NE(r.reason.find("joint 5"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("-125.0 deg, 120.0 deg"), std::string::npos) << r.reason;
  o.min_joint_limit_margin_deg = 1;
  EXPECT_TRUE(check_reach(m, {s}, o).ok);
}

// A wrist that winds 300 deg along a pass (a closed outline turns the tool a full circle): started on the
// turn nearest the reference (joint 6 at 100.5 deg) it reaches 358.5 deg, and the next pose's small step
// would take it past +360; started a turn lower (-259.5 deg) the whole pass fits. Before, that run-out was
// reported as a 358 deg step ("a configuration change") and the other start turn was never tried.
TEST(Reach, AWristThatRunsOutOfTurnsStartsOnTheOtherTurn) {
  const RobotModel m = robot_model("ur5e");
  const Joints start = {0.3, -1.2, 1.4, -1.8, -1.57, 100.5 * kDeg};
  ReachOptions o;
  for (const IkSolution& s : inverse(m, forward(m, start))) {  // the configuration the motion was made in
    double d = 0;
    for (std::size_t j = 0; j < 6; ++j) d = std::max(d, std::abs(std::remainder(s.q[j] - start[j], 2 * kPi)));
    if (d < 1e-9) o.allowed_configurations = 1u << s.configuration;
  }
  ASSERT_NE(o.allowed_configurations, 0xFFu);
  Joints end = start;
  end[5] = 400.5 * kDeg;
  const ReachResult r = check_reach(m, {joint_line(m, start, end, 150)}, o);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(r.joints[0].front()[5] / kDeg, -259.5, 1e-6);
  EXPECT_NEAR(r.joints[0].back()[5] / kDeg, 40.5, 1e-6);
  // Winding past both limits: refused, naming the joint and its limits.
  Joints from = start, to = start;
  from[5] = 0.5 * kDeg;
  to[5] = 740.5 * kDeg;
  const ReachResult refused = check_reach(m, {joint_line(m, from, to, 370)}, o);
  ASSERT_FALSE(refused.ok);
  EXPECT_EQ(refused.failed_joint, 5) << refused.reason;
  EXPECT_NE(refused.reason.find("joint 6 would pass its limits"), std::string::npos) << refused.reason;
}

TEST(Reach, APassThroughTheWristSingularityIsRefused) {
  for (const char* name : {"ur10e", "irb4600-60-2.05"}) {
    const RobotModel m = robot_model(name);
    // Joint 5 from +20 to -20 deg: the poses are smooth, but in any one configuration joints 4 and 6 turn
    // half a turn where joint 5 passes 0.
    const ReachSegment pass = joint_line(m, {0.3, 0.2, 0.3, 0.4, 20 * kDeg, 0.1}, {0.3, 0.2, 0.3, 0.4, -20 * kDeg, 0.1}, 81);
    // In the configuration the motion was made in it is refused.
    const Joints start = {0.3, 0.2, 0.3, 0.4, 20 * kDeg, 0.1};
    int configuration = -1;
    for (const IkSolution& s : inverse(m, forward(m, start))) {
      double d = 0;
      for (std::size_t j = 0; j < 6; ++j) d = std::max(d, std::abs(std::remainder(s.q[j] - start[j], 2 * kPi)));
      if (d < 1e-9) configuration = s.configuration;
    }
    ASSERT_GE(configuration, 0);
    ReachOptions o;
    o.allowed_configurations = 1u << configuration;
    const ReachResult r = check_reach(m, {pass}, o);
    ASSERT_FALSE(r.ok) << name;
    EXPECT_NE(r.reason.find("wrist singularity"), std::string::npos) << r.reason;
    EXPECT_EQ(r.failed_joint, 4);
    // Without the singularity margin the configuration flip itself is caught.
    o.min_singularity_margin_deg = 0;
    const ReachResult flip = check_reach(m, {pass}, o);
    ASSERT_FALSE(flip.ok) << name;
    EXPECT_NE(flip.reason.find("configuration change"), std::string::npos) << flip.reason;
    EXPECT_GT(flip.failed_pose, 30u);
    EXPECT_LT(flip.failed_pose, 50u);
    // The same motion kept on one side of the singularity passes.
    const ReachSegment half = joint_line(m, {0.3, 0.2, 0.3, 0.4, 40 * kDeg, 0.1}, {0.3, 0.2, 0.3, 0.4, 10 * kDeg, 0.1}, 30);
    EXPECT_TRUE(check_reach(m, {half}).ok) << check_reach(m, {half}).reason;
    // Left free, the check may take the other shoulder (UR) where the wrist is far from singular.
    const ReachResult free = check_reach(m, {pass});
    if (free.ok) {
      EXPECT_GT(free.min_margin_deg, 5);
      EXPECT_FALSE(o.allowed_configurations & (1u << free.configuration[0]));
    }
  }
}

TEST(Reach, AWristThatWindsMoreThanItsRangeFromZeroStartsATurnHigher) {
  const RobotModel m = robot_model("ur5e");
  // Joint 6 from -10 down to -370 deg: from the turn at -10 it runs into -360; started at +350 it ends at -10.
  const ReachSegment pass =
      joint_line(m, {0.3, -1.2, 1.4, -1.8, -1.57, -10 * kDeg}, {0.3, -1.2, 1.4, -1.8, -1.57, -370 * kDeg}, 360);
  const Joints start = {0.3, -1.2, 1.4, -1.8, -1.57, -10 * kDeg};
  ReachOptions o;
  o.min_joint_limit_margin_deg = 1;
  for (const IkSolution& s : inverse(m, forward(m, start))) {  // the configuration the motion was made in
    double d = 0;
    for (std::size_t j = 0; j < 6; ++j) d = std::max(d, std::abs(std::remainder(s.q[j] - start[j], 2 * kPi)));
    if (d < 1e-9) o.allowed_configurations = 1u << s.configuration;
  }
  ASSERT_NE(o.allowed_configurations, 0xFFu);
  const ReachResult r = check_reach(m, {pass}, o);
  ASSERT_TRUE(r.ok) << r.reason;
  EXPECT_NEAR(r.joints[0].front()[5], 350 * kDeg, 1e-6);
  EXPECT_NEAR(r.joints[0].back()[5], -10 * kDeg, 1e-6);
  // A joint that would need more than its whole range is still refused, naming it.
  const ReachSegment too_far = joint_line(m, {0.3, -1.2, 1.4, -1.8, -1.57, 0}, {0.3, -1.2, 1.4, -1.8, -1.57, -730 * kDeg}, 730);
  const ReachResult no = check_reach(m, {too_far}, o);
  ASSERT_FALSE(no.ok);
  EXPECT_EQ(no.failed_joint, 5) << no.reason;
  EXPECT_NE(no.reason.find("joint 6"), std::string::npos) << no.reason;
}

TEST(Reach, BadOptionsAreNamed) {
  ReachOptions o;
  o.max_joint_step_deg = 0;
  EXPECT_THROW(check_reach(robot_model("ur5e"), {}, o), Error);
}

}  // namespace
}  // namespace deflash::kinematics
