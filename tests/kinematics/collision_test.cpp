// The collision check on boxes and a cube mesh placed where the arm, the tool body or the wheel is: each
// named when it comes within the clearance, nothing reported when the obstacle is moved away, and the wheel
// allowed to touch the part (it grinds it) but not the fixture.
#include <gtest/gtest.h>

#include <string>

#include "deflash/kinematics/collision.hpp"

namespace deflash::kinematics {
namespace {

constexpr double kPi = 3.14159265358979323846;

ReachResult one_pose(const Joints& q) {
  ReachResult r;
  r.ok = true;
  r.joints = {{q}};
  return r;
}

// A cube of side s centred at c, 12 triangles.
void add_cube(CollisionScene& scene, const Eigen::Vector3d& c, double s) {
  const int base = int(scene.part_vertices_base.size());
  for (int i = 0; i < 8; ++i)
    scene.part_vertices_base.push_back(c + s / 2 * Eigen::Vector3d(i & 1 ? 1 : -1, i & 2 ? 1 : -1, i & 4 ? 1 : -1));
  const int faces[12][3] = {{0, 1, 3}, {0, 3, 2}, {4, 6, 7}, {4, 7, 5}, {0, 4, 5}, {0, 5, 1},
                            {2, 3, 7}, {2, 7, 6}, {0, 2, 6}, {0, 6, 4}, {1, 5, 7}, {1, 7, 3}};
  for (const auto& f : faces) scene.part_triangles.emplace_back(base + f[0], base + f[1], base + f[2]);
}

const Joints kPose = {0.3, -1.2, 1.4, -1.8, -1.57, 0.2};

TEST(Collision, ABoxOnTheForearmIsNamedAndOneAwayIsNot) {
  const RobotModel m = robot_model("ur5e");
  std::vector<Eigen::Vector3d> points;
  std::vector<double> radii;
  arm_capsules(m, kPose, points, radii);
  ASSERT_EQ(points.size(), radii.size() + 1);
  // The capsule chain ends at the flange.
  EXPECT_LT((points.back() - forward(m, kPose).translation()).norm(), 1e-9);
  CollisionScene scene;
  Box box;
  box.name = "fixture";
  box.size_mm = Eigen::Vector3d(40, 40, 40);
  box.T_box_to_base.translation() = (points[1] + points[2]) / 2;  // the forearm's middle
  scene.boxes = {box};
  CollisionTool tool;
  tool.T_flange_to_tcp.translation() = Eigen::Vector3d(0, 0, 150);
  const CollisionResult hit = check_collisions(m, one_pose(kPose), tool, scene, {}, {"contact of span 1 pass 1"});
  ASSERT_FALSE(hit.ok);
  EXPECT_NE(hit.reason.find("forearm"), std::string::npos) << hit.reason;
  EXPECT_NE(hit.reason.find("fixture"), std::string::npos) << hit.reason;
  EXPECT_NE(hit.reason.find("contact of span 1 pass 1"), std::string::npos) << hit.reason;
  scene.boxes[0].T_box_to_base.translation() += Eigen::Vector3d(0, 0, 2000);
  EXPECT_TRUE(check_collisions(m, one_pose(kPose), tool, scene).ok);
}

TEST(Collision, TheWheelMayTouchThePartButNotTheFixture) {
  const RobotModel m = robot_model("irb4600-60-2.05");
  const Joints q = {0.1, 0.4, -0.3, 0.2, 1.0, 0.3};
  CollisionTool tool;
  tool.T_flange_to_tcp.translation() = Eigen::Vector3d(0, 0, 300);
  tool.wheel_radius_mm = 25;
  const Eigen::Isometry3d tcp = forward(m, q) * tool.T_flange_to_tcp;
  const Eigen::Vector3d z = tcp.linear().col(2);
  // A 100 mm cube just beyond the TCP along z_tool: the wheel touches its face.
  CollisionScene part;
  add_cube(part, tcp.translation() + 50.0 * z, 100);
  EXPECT_TRUE(check_collisions(m, one_pose(q), tool, part).ok) << check_collisions(m, one_pose(q), tool, part).reason;
  // Pushed 100 mm further into it, the tool body reaches the part.
  CollisionScene deep;
  add_cube(deep, tcp.translation() - 60.0 * z, 100);
  const CollisionResult body = check_collisions(m, one_pose(q), tool, deep);
  ASSERT_FALSE(body.ok);
  EXPECT_NE(body.reason.find("part"), std::string::npos) << body.reason;
  // The same cube as a fixture: the wheel may not touch it.
  CollisionScene fixture;
  Box box;
  box.name = "fixture";
  box.size_mm = Eigen::Vector3d(100, 100, 100);
  box.T_box_to_base.translation() = tcp.translation() + 52.0 * z;
  fixture.boxes = {box};
  const CollisionResult wheel = check_collisions(m, one_pose(q), tool, fixture);
  ASSERT_FALSE(wheel.ok);
  EXPECT_NE(wheel.reason.find("wheel"), std::string::npos) << wheel.reason;
  (void)kPi;
}

}  // namespace
}  // namespace deflash::kinematics
