#pragma once
// The supervised run of one program on a controller: nothing moves unless the cell is armed and the job
// released; the controller's mode is checked before the start (powered, no safety stop, remote control, not
// manual); then the run is followed sample by sample until it ends, and the measured TCP path is compared
// with the planned one.
//
// Ends (ExecutionResult::state): "finished" (the program ran to its end and the TCP reached the last planned
// point), "aborted" (stopped by the controller - protective or emergency stop, runtime error - or by an
// abort request; the reason says which), "failed" (the link to the controller broke, the program ended short
// of its path, or the controller refused or did not answer; a broken link is never resumed: the program is
// stopped and the job fails), "refused" (not armed, not released, or the controller not ready: nothing moved).
//
// Deviation: each sample's distance from the planned polyline (robot base frame, mm), searched forward from
// the segment the previous sample was nearest to (passes over the same fin at different depths are not
// mistaken for each other). Samples before the TCP first comes onto the first planned segment (the joint
// move to the start, whose path the plan does not fix) are not compared.
#include <chrono>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "deflash/controller/controller.hpp"
#include "deflash/controller/urscript.hpp"

namespace deflash::controller {

struct PlannedPoint {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();  // TCP, robot base frame
  bool contact = false;                                   // reached by a contact (force-controlled) move
};

// The TCP targets of a URScript program in order (movej joint targets through the model's forward
// kinematics and the program's set_tcp).
std::vector<PlannedPoint> planned_path(const ScriptProgram& program, const std::string& robot_model);

struct ExecutionGate {
  bool armed = false;     // the cell's configuration allows motion
  bool released = false;  // the job was released (by the MES or deflashctl release)
};

struct ExecutionOptions {
  std::chrono::milliseconds progress_interval{500};
  std::chrono::milliseconds stall_timeout{3000};  // no data for this long: the link is lost
  double start_tolerance_mm = 2;   // the TCP is on the first planned segment
  double end_tolerance_mm = 2;     // and at the planned end
  double contact_force_n = 2;      // |TCP force| at or above: in contact (force range)
};

struct ExecutionProgress {
  std::size_t waypoints_done = 0, waypoints_total = 0;
  std::size_t passes_done = 0, passes_total = 0;
  TcpSample sample;
};

struct ExecutionResult {
  std::string state;                  // finished, aborted, failed, refused
  std::string reason;
  std::string controller;             // describe() and version
  std::int64_t started_ns = 0, finished_ns = 0;  // wall clock (UTC ns); 0: not started
  std::vector<TcpSample> samples;     // at the controller's rate
  double max_deviation_mm = 0;
  double max_deviation_time_s = 0;
  std::size_t compared_samples = 0;
  bool contact = false;               // any sample at or above contact_force_n
  double force_min_n = 0, force_max_n = 0;  // |TCP force| over contact samples
  ExecutionProgress progress;
};

struct ExecutionCallbacks {
  std::function<void(const std::string& what)> uploaded, started;  // what: for people
  std::function<void(const ExecutionProgress&)> progress;
  // Polled during the run: a non-empty reason stops the program (abort).
  std::function<std::string()> abort_requested;
};

ExecutionResult execute_program(Controller& controller, const std::string& name, const std::string& program,
                                const std::vector<PlannedPoint>& plan, const ExecutionGate& gate,
                                const ExecutionCallbacks& callbacks = {}, const ExecutionOptions& options = {});

// Deviation and force range of samples against a plan (what execute_program fills in), for a result read
// back from elsewhere.
void measure(ExecutionResult& result, const std::vector<PlannedPoint>& plan, const ExecutionOptions& options = {});

// deflash.execution/1 (docs/robots.md) as JSON text, 2-space indent, '\n' at the end.
std::string execution_json(const ExecutionResult& result, const std::string& job_id);

}  // namespace deflash::controller
