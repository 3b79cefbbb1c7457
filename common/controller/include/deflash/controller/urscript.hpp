#pragma once
// What a URScript program commands, as far as the emulator and the supervision need it: the motion
// statements movej / movel / movep with their targets and speeds, force_mode / end_force_mode, set_tcp, in
// execution order. Calls of functions the program defines (def name(args): ... end) are expanded with their
// arguments, so `press(p[...], 0.01, 20.0)` of the generated programs becomes its force_mode and movel.
// Everything else (comments, set_payload, zero_ftsensor, ...) is skipped. Not a URScript interpreter: no
// variables, no control flow; a statement it cannot read is an Error naming its line.
//
// Units as in URScript: poses p[x, y, z (m), rx, ry, rz (rotation vector, rad)], joints rad, v m/s (movel,
// movep) or rad/s (movej), force N.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace deflash::controller {

struct ScriptMove {
  enum class Kind { movej_joints, movej_pose, movel, movep };
  Kind kind = Kind::movel;
  std::array<double, 6> target{};  // pose or joints
  double v = 0, a = 0, r = 0;      // speed, acceleration, blend radius (m)
  bool in_force_mode = false;
  double force_n = 0;              // the commanded force along the task frame's z (force_mode's wrench[2])
  int line = 0;                    // of the statement in the program (1-based)
};

struct ScriptProgram {
  std::string name;                            // the top-level def's name
  std::array<double, 6> tcp{};                 // the last set_tcp before the first move (flange to TCP)
  std::vector<ScriptMove> moves;
};

ScriptProgram read_urscript(const std::string& text);

// A UR pose p[x..rz] (m, rotation vector) as a position in mm and a rotation matrix, and back.
Eigen::Vector3d pose_position_mm(const std::array<double, 6>& pose);
Eigen::Matrix3d pose_rotation(const std::array<double, 6>& pose);
std::array<double, 6> ur_pose(const Eigen::Vector3d& position_mm, const Eigen::Matrix3d& rotation);

}  // namespace deflash::controller
