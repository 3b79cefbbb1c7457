// The configuration file's process: and robot: keys for the cell (deploy/config/pipeline.example.yaml):
// read into the options, unknown keys and bad values named.
#include <gtest/gtest.h>

#include <string>

#include "deflash/core/error.hpp"
#include "deflash/pipeline/options.hpp"

namespace deflash::pipeline {
namespace {

std::string error_of(const std::string& yaml) {
  try {
    validate(parse_options(yaml, "cell.yaml"));
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(CellOptions, ProcessAndRobotKeysAreRead) {
  const PipelineOptions o = parse_options(
      "process:\n  max_depth_per_pass_mm: 0.3\n  tilt_deg: -35\n  alloy: cast_iron\n"
      "  removal_constants: {cast_iron: 0.2}\nrobot:\n  program_format: urscript\n  reach:\n"
      "    max_joint_step_deg: 20\n  collision:\n    clearance_mm: 8\n    pose_stride: 3\n",
      "cell.yaml");
  validate(o);
  EXPECT_EQ(o.cell.process.max_depth_per_pass_mm, 0.3);
  EXPECT_EQ(o.cell.process.tilt_deg, -35);
  EXPECT_EQ(o.cell.alloy, "cast_iron");
  EXPECT_EQ(o.cell.removal_constants.at("cast_iron"), 0.2);
  EXPECT_EQ(o.cell.removal_constants.at("steel"), 0.1);  // the defaults stay
  EXPECT_EQ(o.cell.format, process::ProgramFormat::urscript);
  EXPECT_EQ(o.cell.reach.max_joint_step_deg, 20);
  EXPECT_EQ(o.cell.collision.clearance_mm, 8);
  EXPECT_EQ(o.cell.collision.pose_stride, 3u);
  // The old robot keys still work beside them.
  EXPECT_EQ(parse_options("robot:\n  speed_mm_s: 40\n  program_format: krl\n", "c.yaml").rapid.speed_mm_s, 40);
}

TEST(CellOptions, BadKeysAndValuesAreNamed) {
  EXPECT_NE(error_of("process:\n  depth_mm: 1\n").find("process.depth_mm"), std::string::npos);
  EXPECT_NE(error_of("process:\n  max_depth_per_pass_mm: -1\n").find("process.max_depth_per_pass_mm"), std::string::npos);
  EXPECT_NE(error_of("process:\n  alloy: titanium\n").find("process.alloy: 'titanium' has no removal constant"),
            std::string::npos);
  EXPECT_NE(error_of("robot:\n  program_format: kuka\n").find("robot.program_format"), std::string::npos);
  EXPECT_NE(error_of("robot:\n  reach:\n    max_joint_step_deg: 0\n").find("robot.reach.max_joint_step_deg"),
            std::string::npos);
  EXPECT_NE(error_of("robot:\n  collision:\n    clearance_mm: -3\n").find("robot.collision.clearance_mm"),
            std::string::npos);
  EXPECT_EQ(error_of("process:\n  lead_deg: 10\n"), "");
}

}  // namespace
}  // namespace deflash::pipeline
