#pragma once
// robot-gateway's supervised execution (docs/robots.md): with `robot_gateway.controller` configured, each
// job's program waits for its release (JobRequest.released or a JobControl RELEASE), runs on the cell's
// controller through deflash::controller, and its progress, end and measured path go on the bus
// (ExecutionReport, MeasuredPath). One program at a time, in the order the jobs came; a JobControl ABORT
// stops a running program or drops a waiting one.
#include <memory>
#include <string>
#include <vector>

#include "deflash/controller/controller.hpp"
#include "deflash/controller/execution.hpp"
#include "deflash/pipeline/yaml_section.hpp"
#include "deflash/service/service_main.hpp"

namespace deflash::gateway {

struct ControllerSettings {
  std::string brand;                 // "ur"; empty: no controller (programs are only written)
  controller::UrEndpoint ur;
  bool armed = false;                // the cell may move: without it every job is refused
};

// robot_gateway.controller: {brand, host, dashboard_port, secondary_port, rtde_port, rtde_frequency_hz,
// timeout_ms, armed}. Throws Error for an unknown brand or key.
ControllerSettings read_controller_settings(pipeline::YamlSection& robot_gateway);
// --ur-controller HOST:DASHBOARD:SECONDARY:RTDE (ports); throws Error naming the flag otherwise.
void set_ur_endpoint(ControllerSettings& settings, const std::string& flag);

class Supervisor {
 public:
  Supervisor(service::ServiceContext& context, ControllerSettings settings);
  ~Supervisor();  // a running program is stopped
  Supervisor(const Supervisor&) = delete;
  Supervisor& operator=(const Supervisor&) = delete;

  // Queues a job's program (URScript) with its planned TCP path (robot base frame).
  void submit(const std::string& job_id, std::string program, std::vector<controller::PlannedPoint> plan);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace deflash::gateway
