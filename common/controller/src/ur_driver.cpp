// Universal Robots driver: RTDE for the state at the controller's rate, the secondary client interface
// for the script and the controller's messages (runtime exceptions, safety events), the dashboard server
// for the mode checks and stop.
#include <algorithm>
#include <sstream>

#include "deflash/controller/controller.hpp"
#include "deflash/controller/socket.hpp"
#include "deflash/controller/ur_wire.hpp"
#include "deflash/controller/urscript.hpp"
#include "deflash/core/error.hpp"

namespace deflash::controller {

namespace {

using namespace std::chrono_literals;

std::string join_names() {
  std::string names;
  for (const ur::RtdeVariable& v : ur::rtde_variables()) names += (names.empty() ? "" : ",") + std::string(v.name);
  return names;
}

class UrController final : public Controller {
 public:
  explicit UrController(UrEndpoint endpoint) : e_(std::move(endpoint)) {}

  std::string describe() const override { return "Universal Robots controller at " + e_.host; }

  void connect() override {
    dashboard_ = connect_tcp(e_.host, e_.dashboard_port, e_.timeout);
    const std::string greeting = dashboard_.receive_line(e_.timeout);
    require(greeting.find("Dashboard Server") != std::string::npos,
            "dashboard server at " + dashboard_.peer() + " greeted with '" + greeting + "'");
    secondary_ = connect_tcp(e_.host, e_.secondary_port, e_.timeout);
    connect_rtde();
  }

  ControllerStatus status() override {
    ControllerStatus s;
    s.controller_version = version_;
    s.robot_mode = after_colon(dashboard("robotmode"));
    s.safety_mode = after_colon(dashboard("safetystatus"));
    s.powered = s.robot_mode == "RUNNING";
    s.safety_ok = s.safety_mode == "NORMAL" || s.safety_mode == "REDUCED";
    // "is in remote control" exists from PolyScope 5.6 on (e-Series); CB3 has no remote mode to check.
    const std::string remote = dashboard("is in remote control");
    s.remote = remote == "true" || remote.find("understand") != std::string::npos;
    const std::string mode = dashboard("get operational mode");
    s.operational_mode = mode == "MANUAL" || mode == "AUTOMATIC" ? mode : "";
    return s;
  }

  void upload(const std::string& name, const std::string& program) override {
    // The secondary interface has no upload: the script is checked here and sent by start().
    const ScriptProgram parsed = read_urscript(program);
    require(!parsed.moves.empty(), "URScript program " + name + " has no moves");
    script_ = program;
    if (script_.empty() || script_.back() != '\n') script_ += '\n';
  }

  void start() override {
    require(!script_.empty(), "no program uploaded to start");
    messages_.clear();
    exceptions_.clear();
    secondary_.send_all(script_);
    // The controller runs a script sent to the secondary port at once: wait until RTDE shows it playing.
    const auto deadline = std::chrono::steady_clock::now() + e_.timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      Poll p = poll(20ms);
      if (!p.fault.empty()) throw Error("the controller did not start the program: " + p.fault);
      if (p.running) {
        pending_.insert(pending_.end(), p.samples.begin(), p.samples.end());
        return;
      }
    }
    throw Error("the controller did not start the program within " + std::to_string(e_.timeout.count()) +
                " ms (runtime state " + ur::runtime_state_name(last_.runtime_state) + ")");
  }

  void stop() override {
    std::string answer;
    try {
      answer = dashboard("stop");
    } catch (const Error&) {
      // The dashboard link may be what broke: one new connection before giving up.
      dashboard_ = connect_tcp(e_.host, e_.dashboard_port, e_.timeout);
      dashboard_.receive_line(e_.timeout);
      answer = dashboard("stop");
    }
    if (answer.rfind("Stopped", 0) == 0) return;
    // "Failed to execute: stop" also when nothing runs (any more), e.g. a stop whose reply the broken link lost.
    const std::string state = dashboard("programState");
    require(state.rfind("STOPPED", 0) == 0,
            "the dashboard server did not stop the program: '" + answer + "', program state '" + state + "'");
  }

  Poll poll(std::chrono::milliseconds timeout) override {
    Poll p;
    p.samples = std::move(pending_);
    pending_.clear();
    read_messages();
    try {
      std::string data = rtde_.receive_some(timeout);
      buffer_ += data;
      while (buffer_.size() >= 3) {
        ur::Reader header(buffer_);
        const std::uint16_t size = header.u16();
        const std::uint8_t type = header.u8();
        require(size >= 3, "RTDE: package size " + std::to_string(size));
        if (buffer_.size() < size) break;
        const std::string payload = buffer_.substr(3, size - 3u);
        buffer_.erase(0, size);
        if (type != ur::RTDE_DATA_PACKAGE || payload.empty() || std::uint8_t(payload[0]) != recipe_) continue;
        last_ = ur::decode_state(payload.substr(1));
        TcpSample s;
        s.time_s = last_.timestamp_s;
        s.position_mm = Eigen::Vector3d(last_.actual_tcp_pose[0], last_.actual_tcp_pose[1], last_.actual_tcp_pose[2]) * 1000.0;
        s.rotation_vector = Eigen::Vector3d(last_.actual_tcp_pose[3], last_.actual_tcp_pose[4], last_.actual_tcp_pose[5]);
        s.force_n = Eigen::Vector3d(last_.actual_tcp_force[0], last_.actual_tcp_force[1], last_.actual_tcp_force[2]);
        s.joints_rad = last_.actual_q;
        p.samples.push_back(s);
      }
    } catch (const Error& error) {
      p.connection_lost = true;
      p.fault = std::string("connection to RTDE lost: ") + error.what();
      return p;
    }
    p.running = last_.runtime_state == ur::RUNTIME_PLAYING || last_.runtime_state == ur::RUNTIME_RESUMING;
    const bool safety_stop = last_.safety_mode != 0 && last_.safety_mode != ur::SAFETY_MODE_NORMAL &&
                             last_.safety_mode != ur::SAFETY_MODE_REDUCED;
    // The controller's explanation comes over the secondary interface and may trail the state change.
    if ((safety_stop && messages_.empty()) || (!p.running && was_running_ && exceptions_.empty())) read_messages(200ms);
    was_running_ = p.running;
    if (last_.safety_mode != 0 && last_.safety_mode != ur::SAFETY_MODE_NORMAL && last_.safety_mode != ur::SAFETY_MODE_REDUCED) {
      p.fault = std::string("safety mode ") + ur::safety_mode_name(last_.safety_mode) + latest_message();
    } else if (!p.running && !exceptions_.empty()) {
      p.fault = exceptions_.back();
    }
    return p;
  }

 private:
  void connect_rtde() {
    rtde_ = connect_tcp(e_.host, e_.rtde_port, e_.timeout);
    ur::Reader version(request(ur::RTDE_REQUEST_PROTOCOL_VERSION, ur::Writer().u16(2).data()));
    require(version.u8() == 1, "RTDE at " + rtde_.peer() + " does not accept protocol version 2 (PolyScope >= 3.4 / 5.0 needed)");
    ur::Reader control(request(ur::RTDE_GET_URCONTROL_VERSION, ""));
    const std::uint32_t major = control.u32(), minor = control.u32(), bugfix = control.u32(), build = control.u32();
    version_ = "URControl " + std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(bugfix) + "." +
               std::to_string(build);
    ur::Reader outputs(request(ur::RTDE_CONTROL_PACKAGE_SETUP_OUTPUTS,
                               ur::Writer().f64(e_.rtde_frequency_hz).bytes(join_names()).data()));
    recipe_ = outputs.u8();
    const std::string types = outputs.rest();
    std::string expected;
    for (const ur::RtdeVariable& v : ur::rtde_variables()) expected += (expected.empty() ? "" : ",") + std::string(v.type);
    require(types == expected, "RTDE at " + rtde_.peer() + " refused the output recipe " + join_names() +
                                   ": types '" + types + "' (NOT_FOUND: the controller lacks the variable)");
    ur::Reader started(request(ur::RTDE_CONTROL_PACKAGE_START, ""));
    require(started.u8() == 1, "RTDE at " + rtde_.peer() + " refused to start the data packages");
  }

  // Sends a control package and returns the payload of the reply of the same type (text messages and data
  // packages in between are skipped).
  std::string request(std::uint8_t type, const std::string& payload) {
    rtde_.send_all(ur::rtde_package(type, payload));
    const auto deadline = std::chrono::steady_clock::now() + e_.timeout;
    for (;;) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0)
        throw Error("RTDE at " + rtde_.peer() + ": no reply to '" + std::string(1, char(type)) + "' within " +
                    std::to_string(e_.timeout.count()) + " ms");
      ur::Reader header(rtde_.receive_exact(3, left));
      const std::uint16_t size = header.u16();
      const std::uint8_t got = header.u8();
      require(size >= 3, "RTDE: package size " + std::to_string(size));
      std::string body = rtde_.receive_exact(size - 3u, e_.timeout);
      if (got == type) return body;
    }
  }

  std::string dashboard(const std::string& command) {
    dashboard_.send_all(command + "\n");
    return dashboard_.receive_line(e_.timeout);
  }

  static std::string after_colon(const std::string& answer) {
    const std::size_t colon = answer.find(':');
    std::string value = colon == std::string::npos ? answer : answer.substr(colon + 1);
    value.erase(0, value.find_first_not_of(' '));
    return value;
  }

  // Takes what the secondary interface sent; waits up to `wait` for a message when none came yet.
  void read_messages(std::chrono::milliseconds wait = 0ms) {
    const std::size_t had = messages_.size() + exceptions_.size();
    const auto deadline = std::chrono::steady_clock::now() + wait;
    try {
      for (;;) {
        auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
        if (left < 0ms || messages_.size() + exceptions_.size() > had) left = 0ms;
        const std::string more = secondary_.receive_some(left);
        if (more.empty()) break;
        secondary_buffer_ += more;
        decode_messages();
      }
    } catch (const Error&) {
      // the secondary link is only for messages; RTDE decides whether the controller is gone
    }
  }

  void decode_messages() {
    ur::RobotMessage m;
    bool is_message = false;
    while (ur::next_secondary_package(secondary_buffer_, m, is_message)) {
      if (!is_message) continue;
      if (m.message_type == 10)
        exceptions_.push_back("runtime exception at line " + std::to_string(m.line) + ": " + m.text);
      else if (m.message_type == 6)
        messages_.push_back(m.code ? "C" + std::to_string(m.code) + "A" + std::to_string(m.argument) + " " + m.text : m.text);
    }
  }

  std::string latest_message() const { return messages_.empty() ? "" : ": " + messages_.back(); }

  UrEndpoint e_;
  Socket dashboard_, secondary_, rtde_;
  std::string version_, script_, buffer_, secondary_buffer_;
  std::uint8_t recipe_ = 0;
  bool was_running_ = false;
  ur::RtdeState last_;
  std::vector<TcpSample> pending_;
  std::vector<std::string> messages_, exceptions_;
};

}  // namespace

std::unique_ptr<Controller> make_ur_controller(const UrEndpoint& endpoint) {
  return std::make_unique<UrController>(endpoint);
}

}  // namespace deflash::controller
