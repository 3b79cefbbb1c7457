// A cell job end to end on generated geometry: a 300 mm straight flash line in front of a UR10e (and an
// IRB 4600) is planned, reached and programmed; moved out of the arm's reach it is refused with the pose
// and no program; a program format for another brand is refused.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

#include "deflash/core/error.hpp"
#include "deflash/process/cell_job.hpp"

namespace deflash::process {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Along +x in the scan frame; z_tool = -z (down into the part), y_tool = z x x.
robot::ToolPath line_path() {
  robot::ToolPath path;
  Eigen::Matrix3d R;
  R.col(0) = Eigen::Vector3d::UnitX();
  R.col(2) = -Eigen::Vector3d::UnitZ();
  R.col(1) = R.col(2).cross(R.col(0));
  for (int i = 0; i <= 150; ++i) {
    robot::Pose p;
    p.position_mm = Eigen::Vector3d(2.0 * i, 0, 0);
    p.orientation = Eigen::Quaterniond(R);
    path.waypoints_scan.push_back(p);
  }
  path.spacing_mm = 2;
  return path;
}

FlashProfile steps() {
  FlashProfile f;
  for (int s = 0; s <= 300; ++s) {
    f.s_mm.push_back(s);
    f.height_mm.push_back(s >= 50 && s <= 120 ? 0.9 : s >= 200 && s <= 240 ? 0.3 : 0);
  }
  return f;
}

robot::Calibration cell(const std::string& model, const Eigen::Vector3d& scan_origin_in_base) {
  robot::Calibration c;
  c.id = "test cell";
  c.robot_model = model;
  c.T_scan_to_base.topRightCorner<3, 1>() = scan_origin_in_base;
  c.tool.T_flange_to_tcp(2, 3) = 150;
  c.tool.wheel_radius_mm = 25;
  return c;
}

TEST(CellJob, AReachableLineIsPlannedCheckedAndProgrammed) {
  CellOptions o;
  o.format = ProgramFormat::urscript;
  const robot::Calibration c = cell("ur10e", Eigen::Vector3d(-150, -700, 100));
  const CellJob job = plan_cell_job(line_path(), steps(), c, o, "job-1", "P-1");
  ASSERT_TRUE(job.reach.ok) << job.reach.reason;
  EXPECT_GT(job.reach.min_margin_deg, 5);
  ASSERT_EQ(job.programs.size(), 1u);
  EXPECT_EQ(job.programs[0].name, "program.script");
  // The program starts joint-wise in the configuration the reach check found (rad, 6 decimals).
  const auto& q0 = job.reach.joints.front().front();
  char movej[200];
  std::snprintf(movej, sizeof movej, "  movej([%.6f, %.6f, %.6f, %.6f, %.6f, %.6f], a=0.5, v=0.2)", q0[0], q0[1], q0[2], q0[3],
                q0[4], q0[5]);
  EXPECT_NE(job.programs[0].text.find(movej), std::string::npos) << movej;
  // Every joint vector found reproduces its TCP position through the tool.
  const kinematics::RobotModel m = kinematics::robot_model("ur10e");
  for (std::size_t k = 0; k < job.reach.joints.size(); ++k)
    for (std::size_t i = 0; i < job.reach.joints[k].size(); ++i) {
      const Eigen::Isometry3d tcp = kinematics::forward(m, job.reach.joints[k][i]) * Eigen::Isometry3d(c.tool.T_flange_to_tcp);
      EXPECT_LT((tcp.translation() - job.tcp_base_mm[k][i]).norm(), 1e-6);
    }
  const auto plan = nlohmann::json::parse(plan_json(job, c, "job-1", "P-1"));
  EXPECT_EQ(plan["schema"], "deflash.plan/1");
  ASSERT_EQ(plan["spans"].size(), 2u);
  EXPECT_EQ(plan["spans"][0]["passes"], 2);
  EXPECT_DOUBLE_EQ(plan["spans"][0]["s_from_mm"].get<double>(), 44);
  EXPECT_EQ(plan["spans"][0]["feed_mm_s"].size(), 2u);
  EXPECT_EQ(plan["reach"]["ok"], true);
  EXPECT_TRUE(plan["reach"]["failed_pose"].is_null());
  double sum = 0;
  for (const auto& move : plan["moves"]) sum += move["time_s"].get<double>();
  EXPECT_NEAR(plan["cycle_time_s"].get<double>(), sum, 1e-9);
  EXPECT_GT(reach_png(job).size(), 1000u);

  // The same line for an IRB 4600 in front of it, as RAPID.
  o.format = ProgramFormat::rapid;
  const CellJob abb = plan_cell_job(line_path(), steps(), cell("irb4600-60-2.05", Eigen::Vector3d(1200, -150, 600)), o, "job-1", "P-1");
  ASSERT_TRUE(abb.reach.ok) << abb.reach.reason;
  ASSERT_EQ(abb.programs.size(), 1u);
  EXPECT_EQ(abb.programs[0].name, "program.mod");
  // Its MoveAbsJ joints (degrees) put the TCP on the first approach pose (work object = base here).
  const std::string& mod = abb.programs[0].text;
  const std::size_t at = mod.find("    MoveAbsJ [[");
  ASSERT_NE(at, std::string::npos);
  kinematics::Joints q{};
  ASSERT_EQ(std::sscanf(mod.c_str() + at, "    MoveAbsJ [[%lf,%lf,%lf,%lf,%lf,%lf]", &q[0], &q[1], &q[2], &q[3], &q[4], &q[5]), 6);
  for (double& v : q) v *= kPi / 180;
  const robot::Calibration abb_cell = cell("irb4600-60-2.05", Eigen::Vector3d(1200, -150, 600));
  const Eigen::Isometry3d tcp = kinematics::forward(kinematics::robot_model("irb4600-60-2.05"), q) *
                                Eigen::Isometry3d(abb_cell.tool.T_flange_to_tcp);
  EXPECT_LT((tcp.translation() - abb.tcp_base_mm.front().front()).norm(), 0.01);
}

TEST(CellJob, AKukaCellGetsAKrlProgram) {
  CellOptions o;
  o.format = ProgramFormat::krl;
  // 300 mm of line from 250 to 550 mm in front of a KR 6 R700 (706 mm reach), 100 mm up, tool down.
  robot::Calibration c = cell("kr6-r700-sixx", Eigen::Vector3d(250, -100, 100));
  c.tool.T_flange_to_tcp(2, 3) = 120;
  const CellJob job = plan_cell_job(line_path(), steps(), c, o, "job-4", "P-1");
  ASSERT_TRUE(job.reach.ok) << job.reach.reason;
  ASSERT_EQ(job.programs.size(), 2u);
  EXPECT_EQ(job.programs[0].name, "program.src");
  EXPECT_NE(job.programs[0].text.find("; robot: kr6-r700-sixx"), std::string::npos);
  EXPECT_NE(job.programs[0].text.find("\nPTP {A1 "), std::string::npos);
  // Further out than the arm reaches: refused.
  const CellJob far = plan_cell_job(line_path(), steps(), cell("kr6-r700-sixx", Eigen::Vector3d(600, -100, 100)), o, "j", "p");
  EXPECT_FALSE(far.reach.ok);
  EXPECT_TRUE(far.programs.empty());
}

TEST(CellJob, AnUnreachableLineIsRefusedWithThePoseAndNoProgram) {
  CellOptions o;
  o.format = ProgramFormat::urscript;
  // The flash starts 1444 mm out: beyond the UR10e's reach (1300 mm to the wrist).
  const robot::Calibration c = cell("ur10e", Eigen::Vector3d(1400, 0, 0));
  const CellJob job = plan_cell_job(line_path(), steps(), c, o, "job-2", "P-1");
  ASSERT_FALSE(job.reach.ok);
  EXPECT_TRUE(job.programs.empty());
  EXPECT_FALSE(job.reach.reason.empty());
  const auto plan = nlohmann::json::parse(plan_json(job, c, "job-2", "P-1"));
  EXPECT_EQ(plan["reach"]["ok"], false);
  EXPECT_FALSE(plan["reach"]["failed_pose"].is_null());
  EXPECT_EQ(plan["reach"]["reason"], job.reach.reason);
  EXPECT_TRUE(plan["programs"].empty());
  EXPECT_GT(reach_png(job).size(), 1000u);
}

TEST(CellJob, WrongBrandAndMissingRobotAreRefused) {
  CellOptions o;
  o.format = ProgramFormat::rapid;
  EXPECT_THROW(plan_cell_job(line_path(), steps(), cell("ur5e", Eigen::Vector3d(0, -500, 0)), o, "j", "p"), Error);
  o.format = ProgramFormat::krl;
  try {
    plan_cell_job(line_path(), steps(), cell("irb4600-60-2.05", Eigen::Vector3d(0, -500, 0)), o, "j", "p");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("KUKA"), std::string::npos) << e.what();
  }
  EXPECT_THROW(plan_cell_job(line_path(), steps(), cell("", Eigen::Vector3d(0, -500, 0)), o, "j", "p"), Error);
}

TEST(CellJob, ProfileAtWaypointsTakesTheHighestNearbyContourPoint) {
  const robot::ToolPath path = line_path();
  const FlashProfile f = profile_at_waypoints(path, {{10.4, 0.5, 0}, {10.9, 0, 0}, {11.2, 0, 0}, {50, 30, 0}},
                                              {0.4, 0.7, 0.2, 5.0});
  ASSERT_EQ(f.s_mm.size(), path.waypoints_scan.size());
  EXPECT_DOUBLE_EQ(f.height_mm[5], 0.7);  // 10.4 and 10.9 are nearest to x = 10
  EXPECT_DOUBLE_EQ(f.height_mm[6], 0.2);  // 11.2 nearest to x = 12
  EXPECT_DOUBLE_EQ(f.height_mm[25], 0);   // 30 mm off: ignored
}

}  // namespace
}  // namespace deflash::process

namespace deflash::process {
namespace {

TEST(CellJob, AFixtureInTheWayIsACollisionAndNoProgram) {
  CellOptions o;
  o.format = ProgramFormat::urscript;
  robot::Calibration c = cell("ur10e", Eigen::Vector3d(-150, -700, 100));
  // A plate whose top is 2 mm below the TCP line at x 100..200 mm: the wheel grinding there touches it.
  robot::Fixture plate;
  plate.T_fixture_to_base.topRightCorner<3, 1>() = Eigen::Vector3d(-150 + 150, -700, 100 - 2 - 10);
  plate.size_mm = Eigen::Vector3d(100, 60, 20);
  c.fixture = plate;
  const CellJob job = plan_cell_job(line_path(), steps(), c, o, "job-3", "P-1");
  ASSERT_TRUE(job.collision_checked);
  ASSERT_FALSE(job.collision.ok);
  ASSERT_FALSE(job.reach.ok);
  EXPECT_NE(job.reach.reason.find("collision"), std::string::npos) << job.reach.reason;
  EXPECT_NE(job.reach.reason.find("fixture"), std::string::npos) << job.reach.reason;
  EXPECT_TRUE(job.programs.empty());
  // Moved 300 mm down, out of the way: no collision, a program.
  c.fixture->T_fixture_to_base(2, 3) -= 300;
  const CellJob clear = plan_cell_job(line_path(), steps(), c, o, "job-3", "P-1");
  EXPECT_TRUE(clear.collision.ok) << clear.collision.reason;
  EXPECT_TRUE(clear.reach.ok) << clear.reach.reason;
  EXPECT_EQ(clear.programs.size(), 1u);
}

}  // namespace
}  // namespace deflash::process
