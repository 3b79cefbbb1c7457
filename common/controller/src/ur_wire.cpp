#include "deflash/controller/ur_wire.hpp"

#include <cstring>

#include "deflash/core/error.hpp"

namespace deflash::controller::ur {

const char* robot_mode_name(std::int32_t mode) {
  switch (mode) {
    case -1: return "NO_CONTROLLER";
    case 0: return "DISCONNECTED";
    case 1: return "CONFIRM_SAFETY";
    case 2: return "BOOTING";
    case 3: return "POWER_OFF";
    case 4: return "POWER_ON";
    case 5: return "IDLE";
    case 6: return "BACKDRIVE";
    case 7: return "RUNNING";
    case 8: return "UPDATING_FIRMWARE";
    default: return "UNKNOWN";
  }
}

const char* safety_mode_name(std::int32_t mode) {
  switch (mode) {
    case 1: return "NORMAL";
    case 2: return "REDUCED";
    case 3: return "PROTECTIVE_STOP";
    case 4: return "RECOVERY";
    case 5: return "SAFEGUARD_STOP";
    case 6: return "SYSTEM_EMERGENCY_STOP";
    case 7: return "ROBOT_EMERGENCY_STOP";
    case 8: return "VIOLATION";
    case 9: return "FAULT";
    case 10: return "VALIDATE_JOINT_ID";
    case 11: return "UNDEFINED_SAFETY_MODE";
    case 12: return "AUTOMATIC_MODE_SAFEGUARD_STOP";
    case 13: return "SYSTEM_THREE_POSITION_ENABLING_STOP";
    default: return "UNKNOWN";
  }
}

const char* runtime_state_name(std::uint32_t state) {
  switch (state) {
    case 0: return "STOPPING";
    case 1: return "STOPPED";
    case 2: return "PLAYING";
    case 3: return "PAUSING";
    case 4: return "PAUSED";
    case 5: return "RESUMING";
    default: return "UNKNOWN";
  }
}

Writer& Writer::u8(std::uint8_t v) {
  data_ += static_cast<char>(v);
  return *this;
}
Writer& Writer::u16(std::uint16_t v) { return u8(static_cast<std::uint8_t>(v >> 8)).u8(static_cast<std::uint8_t>(v)); }
Writer& Writer::u32(std::uint32_t v) {
  return u16(static_cast<std::uint16_t>(v >> 16)).u16(static_cast<std::uint16_t>(v));
}
Writer& Writer::u64(std::uint64_t v) { return u32(static_cast<std::uint32_t>(v >> 32)).u32(static_cast<std::uint32_t>(v)); }
Writer& Writer::f64(double v) {
  std::uint64_t bits = 0;
  std::memcpy(&bits, &v, sizeof bits);
  return u64(bits);
}
Writer& Writer::bytes(const std::string& s) {
  data_ += s;
  return *this;
}

void Reader::need(std::size_t n) const {
  if (data_.size() - at_ < n)
    throw Error("UR package too short: " + std::to_string(n) + " more bytes needed at byte " + std::to_string(at_));
}
std::uint8_t Reader::u8() {
  need(1);
  return static_cast<std::uint8_t>(data_[at_++]);
}
std::uint16_t Reader::u16() {
  const std::uint16_t hi = u8();
  return static_cast<std::uint16_t>((hi << 8) | u8());
}
std::uint32_t Reader::u32() {
  const std::uint32_t hi = u16();
  return (hi << 16) | u16();
}
std::uint64_t Reader::u64() {
  const std::uint64_t hi = u32();
  return (hi << 32) | u32();
}
double Reader::f64() {
  const std::uint64_t bits = u64();
  double v = 0;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}
std::string Reader::bytes(std::size_t n) {
  need(n);
  std::string out = data_.substr(at_, n);
  at_ += n;
  return out;
}
std::string Reader::rest() { return bytes(left()); }

std::string rtde_package(std::uint8_t type, const std::string& payload) {
  require(payload.size() + 3 <= 0xffff, "RTDE package too large");
  return Writer().u16(static_cast<std::uint16_t>(payload.size() + 3)).u8(type).bytes(payload).data();
}

const std::vector<RtdeVariable>& rtde_variables() {
  static const std::vector<RtdeVariable> variables = {
      {"timestamp", "DOUBLE"},           {"actual_TCP_pose", "VECTOR6D"}, {"actual_q", "VECTOR6D"},
      {"actual_TCP_force", "VECTOR6D"},  {"robot_mode", "INT32"},         {"safety_mode", "INT32"},
      {"runtime_state", "UINT32"}};
  return variables;
}

std::string rtde_type_of(const std::string& name) {
  for (const RtdeVariable& v : rtde_variables())
    if (name == v.name) return v.type;
  if (name == "safety_status") return "INT32";
  if (name == "target_TCP_pose" || name == "target_q" || name == "actual_qd") return "VECTOR6D";
  return "";
}

std::string encode_state(std::uint8_t recipe_id, const RtdeState& s) {
  Writer w;
  w.u8(recipe_id).f64(s.timestamp_s);
  for (double v : s.actual_tcp_pose) w.f64(v);
  for (double v : s.actual_q) w.f64(v);
  for (double v : s.actual_tcp_force) w.f64(v);
  w.i32(s.robot_mode).i32(s.safety_mode).u32(s.runtime_state);
  return w.data();
}

RtdeState decode_state(const std::string& payload) {
  Reader r(payload);
  RtdeState s;
  s.timestamp_s = r.f64();
  for (double& v : s.actual_tcp_pose) v = r.f64();
  for (double& v : s.actual_q) v = r.f64();
  for (double& v : s.actual_tcp_force) v = r.f64();
  s.robot_mode = r.i32();
  s.safety_mode = r.i32();
  s.runtime_state = r.u32();
  return s;
}

std::string encode_robot_message(const RobotMessage& m) {
  Writer body;
  body.u64(m.timestamp_us).u8(static_cast<std::uint8_t>(m.message_type == 10 ? 6 : 2)).u8(m.message_type);
  if (m.message_type == 10) {
    body.i32(m.line).i32(m.column).bytes(m.text);
  } else if (m.message_type == 6) {
    body.i32(m.code).i32(m.argument).i32(m.report_level).u8(0).u32(0).bytes(m.text);
  } else {  // 3: version, text "project major.minor.bugfix.build"
    const std::string project = "URControl";
    body.u8(static_cast<std::uint8_t>(project.size())).bytes(project).u8(5).u8(11).i32(0).i32(0).bytes("emulated");
  }
  return Writer().u32(static_cast<std::uint32_t>(body.data().size() + 5)).u8(20).bytes(body.data()).data();
}

bool next_secondary_package(std::string& buffer, RobotMessage& message, bool& is_message) {
  is_message = false;
  if (buffer.size() < 5) return false;
  Reader header(buffer);
  const std::uint32_t length = header.u32();
  require(length >= 5 && length < (1u << 24), "secondary interface: package length " + std::to_string(length));
  if (buffer.size() < length) return false;
  const std::string package = buffer.substr(0, length);
  buffer.erase(0, length);
  Reader r(package, 4);
  if (r.u8() != 20 || r.left() < 10) return true;
  message = RobotMessage{};
  message.timestamp_us = r.u64();
  r.u8();  // source
  message.message_type = r.u8();
  if (message.message_type == 10 && r.left() >= 8) {
    message.line = r.i32();
    message.column = r.i32();
    message.text = r.rest();
    is_message = true;
  } else if (message.message_type == 6 && r.left() >= 17) {
    message.code = r.i32();
    message.argument = r.i32();
    message.report_level = r.i32();
    r.u8();
    r.u32();
    message.text = r.rest();
    is_message = true;
  } else if (message.message_type == 3 && r.left() >= 1) {
    const std::string project = r.bytes(r.u8());
    const int major = r.u8(), minor = r.u8();
    const std::int32_t bugfix = r.i32(), build = r.i32();
    message.text = project + " " + std::to_string(major) + "." + std::to_string(minor) + "." + std::to_string(bugfix) +
                   "." + std::to_string(build);
    is_message = true;
  }
  return true;
}

}  // namespace deflash::controller::ur
