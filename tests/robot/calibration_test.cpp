// Calibration files: transforms read exactly as written, the default work object, and an error naming the
// file and the key for every way a calibration can be wrong.
#include <gtest/gtest.h>

#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include <Eigen/Geometry>

#include "curves.hpp"
#include "deflash/core/error.hpp"
#include "deflash/robot/calibration.hpp"
#include "scratch_dir.hpp"

namespace deflash::robot {
namespace {

using testing::error_of;

Eigen::Matrix4d rigid(double angle, const Eigen::Vector3d& axis, const Eigen::Vector3d& translation_mm) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
  T.translation() = translation_mm;
  return T.matrix();
}

// The 16 numbers row by row, with every digit a double has.
std::string yaml_list(const Eigen::Matrix4d& T) {
  std::ostringstream out;
  out.precision(17);
  out << "[";
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out << T(r, c) << (r == 3 && c == 3 ? "]" : ", ");
  return out.str();
}

const Eigen::Matrix4d kScanToBase = rigid(2.1, Eigen::Vector3d(0.3, -1, 0.2), Eigen::Vector3d(1450.5, -220.25, 980));
const Eigen::Matrix4d kWorkobjectToBase = rigid(-0.4, Eigen::Vector3d::UnitZ(), Eigen::Vector3d(900, 300, 450));

TEST(Calibration, ReadsBothTransformsAsWritten) {
  const std::string text = "id: \"cell-3 2026-11-02\"\nT_scan_to_base: " + yaml_list(kScanToBase) +
                           "\nT_workobject_to_base: " + yaml_list(kWorkobjectToBase) + "\n";
  const Calibration c = parse_calibration(text, "cell.yaml");
  EXPECT_EQ(c.id, "cell-3 2026-11-02");
  EXPECT_EQ(c.T_scan_to_base, kScanToBase);  // 17 digits round-trip every double exactly
  EXPECT_EQ(c.T_workobject_to_base, kWorkobjectToBase);
  // Row-major: the translation is the fourth column, read from entries 4, 8 and 12.
  EXPECT_EQ(c.T_scan_to_base(0, 3), 1450.5);
  EXPECT_EQ(c.T_scan_to_base(1, 3), -220.25);
  // Scan to work object: through the base, p_wobj = inverse(T_wobj_to_base) * T_scan_to_base * p_scan.
  const Eigen::Vector4d p_scan(12, -7, 300, 1);
  const Eigen::Vector4d p_base = kScanToBase * p_scan;
  const Eigen::Vector4d p_wobj = T_scan_to_workobject(c) * p_scan;
  EXPECT_LT((kWorkobjectToBase * p_wobj - p_base).norm(), 1e-9);
  EXPECT_LT((T_scan_to_workobject(c) - kWorkobjectToBase.inverse() * kScanToBase).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Calibration, WorkObjectDefaultsToTheBaseFrame) {
  const Calibration c = parse_calibration("id: lab\nT_scan_to_base: " + yaml_list(kScanToBase), "lab.yaml");
  EXPECT_EQ(c.T_workobject_to_base, Eigen::Matrix4d::Identity());
  EXPECT_LT((T_scan_to_workobject(c) - kScanToBase).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Calibration, LoadsAFileAndNamesItInErrors) {
  deflash::testing::ScratchDir dir;
  const auto file = dir.file("cell-3.yaml");
  std::ofstream(file) << "id: cell-3\nT_scan_to_base: " << yaml_list(kScanToBase) << "\n";
  EXPECT_EQ(load_calibration(file).T_scan_to_base, kScanToBase);
  std::ofstream(file) << "id: cell-3\nT_scan_to_base: [1, 0, 0]\n";
  const std::string bad = error_of([&] { load_calibration(file); });
  EXPECT_NE(bad.find(file.string() + ": T_scan_to_base: expected a list of 16 numbers"), std::string::npos) << bad;
  const std::string missing = error_of([&] { load_calibration(dir.file("absent.yaml")); });
  EXPECT_NE(missing.find("absent.yaml: cannot open"), std::string::npos) << missing;
}

TEST(Calibration, ErrorsNameTheFileTheKeyAndTheProblem) {
  const std::string good_scan = "T_scan_to_base: " + yaml_list(kScanToBase) + "\n";
  Eigen::Matrix4d scaled = kScanToBase;
  scaled.topLeftCorner<3, 3>() *= 1.01;
  Eigen::Matrix4d mirrored = Eigen::Matrix4d::Identity();
  mirrored(2, 2) = -1;
  Eigen::Matrix4d bottom = kWorkobjectToBase;
  bottom(3, 3) = 2;
  // A rotation printed with 4 decimals, as people type them off a screen: visibly not orthonormal.
  const Eigen::Matrix4d rounded = (kScanToBase * 1e4).array().round() / 1e4;
  struct Case {
    std::string yaml;
    std::vector<std::string> expected;
  };
  const std::vector<Case> cases = {
      {good_scan, {"cell.yaml: id: missing"}},
      {"id: \"\"\n" + good_scan, {"cell.yaml: id: expected a non-empty text"}},
      {"id: x\n", {"cell.yaml: T_scan_to_base: missing"}},
      {"id: x\nT_scan_to_base: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0]\n",
       {"cell.yaml: T_scan_to_base: expected a list of 16 numbers", "got 15 entries"}},
      {"id: x\nT_scan_to_base: [1, 0, zero, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n",
       {"T_scan_to_base", "entry 3 is 'zero'"}},
      {"id: x\nT_scan_to_base: 4x4\n", {"T_scan_to_base: expected a list of 16 numbers"}},
      {"id: x\nT_scan_to_base: " + yaml_list(scaled) + "\n",
       {"cell.yaml: T_scan_to_base: rotation part is not orthonormal"}},
      {"id: x\nT_scan_to_base: " + yaml_list(rounded) + "\n", {"T_scan_to_base: rotation part is not orthonormal",
                                                               "8 significant digits"}},
      {"id: x\nT_scan_to_base: " + yaml_list(mirrored) + "\n", {"T_scan_to_base: rotation part has determinant -1"}},
      {"id: x\n" + good_scan + "T_workobject_to_base: " + yaml_list(bottom) + "\n",
       {"cell.yaml: T_workobject_to_base: last row is [0 0 0 2], must be [0 0 0 1]"}},
      {"id: x\n" + good_scan + "T_workobject_to_base: [1, 0, 0, 0, 0, .nan, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]\n",
       {"T_workobject_to_base: has a non-finite entry"}},
      {"id: x\n" + good_scan + "T_scan_to_robot: [1]\n", {"cell.yaml: T_scan_to_robot: unknown key"}},
      {"id: [x\n", {"cell.yaml: not valid YAML"}},
      {"- id\n- T_scan_to_base\n", {"cell.yaml: expected a calibration mapping"}},
  };
  for (const Case& c : cases) {
    const std::string message = error_of([&] { parse_calibration(c.yaml, "cell.yaml"); });
    for (const std::string& part : c.expected)
      EXPECT_NE(message.find(part), std::string::npos) << c.yaml << "\n-> " << message;
  }
  // The rounded rotation really is off by more than the tolerance (so the case above tests the check).
  const Eigen::Matrix3d R = rounded.topLeftCorner<3, 3>();
  EXPECT_GT((R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff(), kRigidTolerance);
}

TEST(Calibration, CheckNamesTheCalibrationAndKey) {
  Calibration c;
  c.id = "bench";
  check(c, "bench");
  c.T_workobject_to_base(0, 1) = 0.5;
  EXPECT_NE(error_of([&] { check(c, "bench"); }).find("bench: T_workobject_to_base: rotation part is not orthonormal"),
            std::string::npos);
}

}  // namespace
}  // namespace deflash::robot

namespace deflash::robot {
namespace {

TEST(Calibration, ReadsTheRobotToolAndFixture) {
  const Eigen::Matrix4d tcp = rigid(0.3, Eigen::Vector3d::UnitX(), Eigen::Vector3d(0, 40, 250));
  const std::string base = "id: cell\nT_scan_to_base: " + yaml_list(kScanToBase) + "\n";
  const Calibration c = parse_calibration(base + "robot: ur10e\ntool:\n  T_flange_to_tcp: " + yaml_list(tcp) +
                                              "\n  wheel_radius_mm: 30\nfixture:\n  T_fixture_to_base: " +
                                              yaml_list(kWorkobjectToBase) + "\n  size_mm: [400, 300, 200]\n",
                                          "cell.yaml");
  EXPECT_EQ(c.robot_model, "ur10e");
  EXPECT_EQ(c.tool.T_flange_to_tcp, tcp);
  EXPECT_EQ(c.tool.wheel_radius_mm, 30);
  EXPECT_EQ(c.tool.mass_kg, 3);
  ASSERT_TRUE(c.fixture.has_value());
  EXPECT_EQ(c.fixture->size_mm, Eigen::Vector3d(400, 300, 200));
  // Without a robot nothing of it is required (the plain RAPID module's calibration).
  EXPECT_TRUE(parse_calibration(base, "cell.yaml").robot_model.empty());
  struct Case {
    std::string yaml, expected;
  };
  const std::vector<Case> cases = {
      {base + "robot: ur10e\n", "cell.yaml: tool: missing"},
      {base + "robot: ur10e\ntool:\n  wheel_radius_mm: 30\n", "tool.T_flange_to_tcp: missing"},
      {base + "robot: ur10e\ntool:\n  T_flange_to_tcp: " + yaml_list(tcp) + "\n", "tool.wheel_radius_mm: missing"},
      {base + "robot: ur10e\ntool:\n  T_flange_to_tcp: " + yaml_list(tcp) + "\n  wheel_radius_mm: -2\n",
       "tool.wheel_radius_mm: -2 must be > 0"},
      {base + "robot: ur10e\ntool:\n  T_flange_to_tcp: " + yaml_list(tcp) + "\n  wheel_radius_mm: 2\n  radius: 3\n",
       "tool.radius: unknown key"},
      {base + "tool:\n  wheel_radius_mm: 2\n", "tool: given without robot"},
      {base + "fixture:\n  size_mm: [1, 2, 3]\n", "fixture: expected T_fixture_to_base"},
  };
  for (const Case& k : cases) {
    const std::string message = error_of([&] { parse_calibration(k.yaml, "cell.yaml"); });
    EXPECT_NE(message.find(k.expected), std::string::npos) << k.yaml << "\n-> " << message;
  }
}

}  // namespace
}  // namespace deflash::robot
