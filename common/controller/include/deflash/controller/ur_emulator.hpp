#pragma once
// An emulated Universal Robots controller for the tests and the demo: the dashboard server, the secondary
// client interface (URScript in, robot messages out) and RTDE (protocol version 2, output recipes, data
// packages at the requested rate) on loopback, with a simulated arm that runs the program's movej / movel /
// movep at their commanded speeds (joint moves as straight lines at joint_move_speed_mm_s; no blending, no
// accelerations), reports the commanded force_mode force as the TCP force, and a tracking error: every
// reported TCP position is off the commanded one by up to tracking_error_mm (deterministic noise).
//
// Faults (options or the dashboard command "emulator fault NAME"): protective-stop (safety mode
// PROTECTIVE_STOP, the program stops, an error message on the secondary interface), drop (the RTDE,
// secondary and dashboard connections are cut; the program keeps running until a dashboard "stop"),
// program-error (a runtime exception at the current line, the program stops), and ack_delay_ms (every reply
// is that late).
#include <array>
#include <cstddef>
#include <memory>
#include <string>

#include <Eigen/Core>

namespace deflash::controller {

struct UrEmulatorOptions {
  std::string host = "127.0.0.1";
  int base_port = 0;            // 0: any free ports; else dashboard base, secondary base+3, RTDE base+5
  std::string model = "ur5e";   // for movej with joint targets (forward kinematics)
  double time_scale = 1;        // simulated seconds per wall second
  double tracking_error_mm = 0.05;
  double joint_move_speed_mm_s = 250;
  bool remote = true;           // "is in remote control"
  std::string operational_mode = "AUTOMATIC";
  bool powered = true;          // robot mode RUNNING, else POWER_OFF
  // Faults after this many simulated seconds of a program (< 0: never).
  double protective_stop_after_s = -1, drop_after_s = -1, program_error_after_s = -1;
  int ack_delay_ms = 0;
};

struct UrEmulatorState {
  bool running = false;          // a program is executing
  int programs_started = 0;
  std::size_t moves_done = 0;
  double travelled_mm = 0;       // TCP path length since the emulator started
  double time_s = 0;             // controller clock
  std::string safety_mode;       // "NORMAL", "PROTECTIVE_STOP"
};

class UrEmulator {
 public:
  explicit UrEmulator(const UrEmulatorOptions& options);
  ~UrEmulator();
  UrEmulator(const UrEmulator&) = delete;
  UrEmulator& operator=(const UrEmulator&) = delete;

  int dashboard_port() const;
  int secondary_port() const;
  int rtde_port() const;
  // "protective-stop", "drop", "program-error"; throws Error for another name.
  void inject(const std::string& fault);
  UrEmulatorState state() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace deflash::controller
