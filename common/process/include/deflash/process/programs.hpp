#pragma once
// A process plan as a robot program in the controller's own language:
//   rapid     ABB RAPID module (.mod) with Force Control: per pass MoveL to the safe point, FCAct,
//             FCPress1LStart to the first contact pose, FCPressL through the pass at its feed and force,
//             FCPressEnd to the retract point, FCDeact; air moves MoveL (the first MoveJ). Units mm, mm/s, N,
//             quaternions [q1..q4] = [w, x, y, z]. Targets in the work object (uframe from the calibration).
//   krl       KUKA KRL program.src + program.dat: the .dat holds the base and tool frames, which the .src
//             copies into BASE_DATA[base_index] / TOOL_DATA[tool_index] and selects; LIN moves with $VEL.CP in
//             m/s and $APO.CDIS in mm; frames {X, Y, Z (mm), A, B, C (deg)}, R = Rz(A) Ry(B) Rx(C). Plain KRL
//             has no force control: contact passes run position-controlled; the planned force is a comment.
//   urscript  Universal Robots script (program.script): movel with poses p[x, y, z (m), rx, ry, rz (rotation
//             vector, rad)] in the base frame, v in m/s; contact moves inside force_mode along the target's
//             z (N), then end_force_mode.
// Every program names the job, the part, the calibration and the robot in its header and each span and
// pass in a comment. The text has no date: the same plan gives the same program, byte for byte.
// What is unsure about each controller's syntax is in docs/process.md.
#include <string>
#include <vector>

#include <Eigen/Core>

#include "deflash/process/plan.hpp"

namespace deflash::process {

enum class ProgramFormat { rapid, krl, urscript };
// "rapid", "krl", "urscript"; throws Error naming the known ones.
ProgramFormat parse_program_format(const std::string& text);
const char* name(ProgramFormat format);

struct ProgramInfo {
  std::string job_id, part, calibration_id, robot_model;
  Eigen::Matrix4d T_workobject_to_base = Eigen::Matrix4d::Identity();  // rapid: wobj uframe; krl: base frame
  Eigen::Matrix4d T_flange_to_tcp = Eigen::Matrix4d::Identity();       // the tool, mm
  double tool_mass_kg = 3;
  int krl_base_index = 1, krl_tool_index = 1;                           // BASE_DATA / TOOL_DATA slots
  double air_zone_mm = 1;                                               // corner zone on air moves
  double contact_zone_mm = 0.5;                                         // and between contact poses
  // The joints (rad, controller convention) of the first pose as the reach check found them: the first move
  // goes there joint-wise (RAPID MoveAbsJ, KRL PTP {A1..A6}, URScript movej([..])), so the controller starts
  // in the configuration that was checked. Empty: the first move goes to the pose (MoveJ / PTP / movej(p)).
  std::vector<double> start_joints_rad;
};

struct ProgramFile {
  std::string name;  // program.mod, program.src, program.dat, program.script
  std::string text;
};

// moves: the plan's moves with their poses already in the program's frame (rapid and krl: the work object /
// base_data frame; urscript: the robot base frame), e.g. moves_in_frame(plan, T). Throws Error for an empty
// plan, a non-finite pose or a non-rigid transform.
std::vector<ProgramFile> write_program(ProgramFormat format, const std::vector<Move>& moves, const ProgramInfo& info);

// The plan's moves with every pose taken into another frame (T_from_to * pose).
std::vector<Move> moves_in_frame(const std::vector<Move>& moves, const Eigen::Matrix4d& T_from_to);

// KUKA A, B, C (degrees) of a rotation, R = Rz(A) Ry(B) Rx(C), B in [-90, 90].
Eigen::Vector3d kuka_abc_deg(const Eigen::Matrix3d& R);
// UR rotation vector (axis * angle, rad), angle in [0, pi].
Eigen::Vector3d rotation_vector(const Eigen::Matrix3d& R);

}  // namespace deflash::process
