#include "deflash/robot/calibration.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

#include <yaml-cpp/yaml.h>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "deflash/geometry/geometry.hpp"

namespace deflash::robot {
namespace {

// A 4x4 transform written as 16 numbers, row-major (the order people read a matrix in).
Eigen::Matrix4d read_matrix(const YAML::Node& node, const std::string& where) {
  const std::string expected = where + ": expected a list of 16 numbers (row-major 4x4, translation in mm)";
  require(node.IsSequence(), expected + ", got '" + YAML::Dump(node) + "'");
  require(node.size() == 16, expected + ", got " + std::to_string(node.size()) + " entries");
  Eigen::Matrix4d T;
  for (std::size_t i = 0; i < 16; ++i) {
    double value = 0;
    try {
      value = node[i].as<double>();
    } catch (const YAML::Exception&) {
      throw Error(expected + ", entry " + std::to_string(i + 1) + " is '" + YAML::Dump(node[i]) + "'");
    }
    T(Eigen::Index(i / 4), Eigen::Index(i % 4)) = value;
  }
  return T;
}

}  // namespace

void check_rigid_transform(const Eigen::Matrix4d& T, const std::string& what) {
  require(T.allFinite(), what + ": has a non-finite entry");
  require(T(3, 0) == 0 && T(3, 1) == 0 && T(3, 2) == 0 && T(3, 3) == 1,
          what + ": last row is [" + format_number(T(3, 0)) + " " + format_number(T(3, 1)) + " " +
              format_number(T(3, 2)) + " " + format_number(T(3, 3)) + "], must be [0 0 0 1]");
  const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
  const double orthonormality = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  require(orthonormality < kRigidTolerance,
          what + ": rotation part is not orthonormal (largest |R^T R - I| entry " + format_number(orthonormality) +
              ", must be < " + format_number(kRigidTolerance) +
              "); a scale or shear is not a rigid transform, and a rotation needs at least 8 significant digits");
  const double det = R.determinant();
  require(std::abs(det - 1) < kRigidTolerance,
          what + ": rotation part has determinant " + format_number(det) +
              ", must be +1 (a negative one is a mirror image: check the handedness of the frames)");
}

void check(const Calibration& calibration, const std::string& what) {
  check_rigid_transform(calibration.T_scan_to_base, what + ": T_scan_to_base");
  check_rigid_transform(calibration.T_workobject_to_base, what + ": T_workobject_to_base");
}

Calibration parse_calibration(const std::string& yaml_text, const std::string& source_name) {
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw Error(source_name + ": not valid YAML: " + e.what());
  }
  require(root.IsMap(), source_name + ": expected a calibration mapping (id, T_scan_to_base, T_workobject_to_base)");
  for (const auto& entry : root) {
    const std::string key = entry.first.IsScalar() ? entry.first.Scalar() : YAML::Dump(entry.first);
    require(key == "id" || key == "T_scan_to_base" || key == "T_workobject_to_base" || key == "robot" ||
                key == "tool" || key == "fixture",
            source_name + ": " + key +
                ": unknown key (known: id, T_scan_to_base, T_workobject_to_base, robot, tool, fixture)");
  }
  Calibration calibration;
  const YAML::Node id = root["id"];
  require(bool(id), source_name + ": id: missing; name the calibration (cell and date) so that every program "
                                  "can be traced to it");
  require(id.IsScalar() && !id.Scalar().empty(),
          source_name + ": id: expected a non-empty text, got '" + YAML::Dump(id) + "'");
  calibration.id = id.Scalar();
  const YAML::Node scan = root["T_scan_to_base"];
  require(bool(scan), source_name + ": T_scan_to_base: missing (the scanner frame in the robot base frame)");
  calibration.T_scan_to_base = read_matrix(scan, source_name + ": T_scan_to_base");
  if (const YAML::Node workobject = root["T_workobject_to_base"])
    calibration.T_workobject_to_base = read_matrix(workobject, source_name + ": T_workobject_to_base");
  if (const YAML::Node robot = root["robot"]) {
    require(robot.IsScalar() && !robot.Scalar().empty(),
            source_name + ": robot: expected the robot model's name (e.g. ur5e), got '" + YAML::Dump(robot) + "'");
    calibration.robot_model = robot.Scalar();
    const YAML::Node tool = root["tool"];
    require(tool && tool.IsMap(), source_name + ": tool: missing; with a robot the calibration names the tool "
                                                "(T_flange_to_tcp, wheel_radius_mm)");
    for (const auto& entry : tool) {
      const std::string key = entry.first.Scalar();
      require(key == "T_flange_to_tcp" || key == "wheel_radius_mm" || key == "mass_kg",
              source_name + ": tool." + key + ": unknown key (known: T_flange_to_tcp, wheel_radius_mm, mass_kg)");
    }
    require(bool(tool["T_flange_to_tcp"]), source_name + ": tool.T_flange_to_tcp: missing (the TCP in the flange frame)");
    calibration.tool.T_flange_to_tcp = read_matrix(tool["T_flange_to_tcp"], source_name + ": tool.T_flange_to_tcp");
    check_rigid_transform(calibration.tool.T_flange_to_tcp, source_name + ": tool.T_flange_to_tcp");
    auto positive = [&](const YAML::Node& node, const std::string& key, double& value) {
      if (!node[key]) return false;
      try {
        value = node[key].as<double>();
      } catch (const YAML::Exception&) {
        throw Error(source_name + ": tool." + key + ": expected a number, got '" + YAML::Dump(node[key]) + "'");
      }
      require(std::isfinite(value) && value > 0,
              source_name + ": tool." + key + ": " + format_number(value) + " must be > 0");
      return true;
    };
    require(positive(tool, "wheel_radius_mm", calibration.tool.wheel_radius_mm),
            source_name + ": tool.wheel_radius_mm: missing (the grinding wheel's radius, mm)");
    positive(tool, "mass_kg", calibration.tool.mass_kg);
  } else {
    require(!root["tool"], source_name + ": tool: given without robot (name the robot model)");
  }
  if (const YAML::Node fixture = root["fixture"]) {
    require(fixture.IsMap() && fixture["T_fixture_to_base"] && fixture["size_mm"],
            source_name + ": fixture: expected T_fixture_to_base (16 numbers) and size_mm ([x, y, z], mm)");
    Fixture f;
    f.T_fixture_to_base = read_matrix(fixture["T_fixture_to_base"], source_name + ": fixture.T_fixture_to_base");
    check_rigid_transform(f.T_fixture_to_base, source_name + ": fixture.T_fixture_to_base");
    const YAML::Node size = fixture["size_mm"];
    require(size.IsSequence() && size.size() == 3, source_name + ": fixture.size_mm: expected [x, y, z] in mm");
    for (std::size_t i = 0; i < 3; ++i) {
      try {
        f.size_mm[Eigen::Index(i)] = size[i].as<double>();
      } catch (const YAML::Exception&) {
        throw Error(source_name + ": fixture.size_mm: expected [x, y, z] in mm");
      }
      require(f.size_mm[Eigen::Index(i)] > 0, source_name + ": fixture.size_mm: every size must be > 0 mm");
    }
    calibration.fixture = f;
  }
  check(calibration, source_name);
  return calibration;
}

Calibration load_calibration(const std::filesystem::path& yaml_file) {
  std::ifstream in(yaml_file);
  require(bool(in), yaml_file.string() + ": cannot open the calibration file");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_calibration(text.str(), yaml_file.string());
}

Eigen::Matrix4d T_scan_to_workobject(const Calibration& calibration) {
  return geometry::inverse_rigid(calibration.T_workobject_to_base) * calibration.T_scan_to_base;
}

}  // namespace deflash::robot
