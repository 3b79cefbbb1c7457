#pragma once
// The byte formats of the Universal Robots interfaces the UR driver and the emulator speak (from Universal
// Robots' public "Real-Time Data Exchange (RTDE) Guide" and "Remote Control Via TCP/IP" / client interface
// documentation). All integers and doubles big-endian (network order).
//
// RTDE (port 30004), protocol version 2: a package is uint16 size (including the 3-byte header), uint8 type,
// payload. Types: 'V' request protocol version (uint16 version -> uint8 accepted), 'v' get URControl version
// (-> uint32 major, minor, bugfix, build), 'O' setup outputs (double frequency Hz, comma-separated names ->
// uint8 recipe id, comma-separated types, "NOT_FOUND" for an unknown name), 'S' start / 'P' pause (-> uint8
// accepted), 'U' data package (uint8 recipe id, the values in recipe order), 'M' text message (uint8 length,
// message, uint8 length, source, uint8 warning level).
//
// Secondary client interface (port 30002): the client sends URScript text (a "def ...: ... end" program
// runs at once); the controller sends packages int32 length (including the header), uint8 type. Type 20 is
// a robot message: uint64 timestamp (us), int8 source, uint8 message type; message type 3 version
// (int8 length, project name, uint8 major, uint8 minor, int32 bugfix, int32 build, build date), 6 error code
// (int32 code, int32 argument, int32 report level, uint8 data type, uint32 data, text), 10 runtime exception
// (int32 line, int32 column, text).
#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace deflash::controller::ur {

enum RtdeType : std::uint8_t {
  RTDE_REQUEST_PROTOCOL_VERSION = 'V',
  RTDE_GET_URCONTROL_VERSION = 'v',
  RTDE_TEXT_MESSAGE = 'M',
  RTDE_DATA_PACKAGE = 'U',
  RTDE_CONTROL_PACKAGE_SETUP_OUTPUTS = 'O',
  RTDE_CONTROL_PACKAGE_SETUP_INPUTS = 'I',
  RTDE_CONTROL_PACKAGE_START = 'S',
  RTDE_CONTROL_PACKAGE_PAUSE = 'P',
};

// robot_mode, safety_mode and runtime_state values (RTDE guide).
enum RobotMode : std::int32_t { ROBOT_MODE_POWER_OFF = 3, ROBOT_MODE_IDLE = 5, ROBOT_MODE_RUNNING = 7 };
enum SafetyMode : std::int32_t {
  SAFETY_MODE_NORMAL = 1, SAFETY_MODE_REDUCED = 2, SAFETY_MODE_PROTECTIVE_STOP = 3, SAFETY_MODE_RECOVERY = 4,
  SAFETY_MODE_SAFEGUARD_STOP = 5, SAFETY_MODE_SYSTEM_EMERGENCY_STOP = 6, SAFETY_MODE_ROBOT_EMERGENCY_STOP = 7,
  SAFETY_MODE_VIOLATION = 8, SAFETY_MODE_FAULT = 9
};
enum RuntimeState : std::uint32_t {
  RUNTIME_STOPPING = 0, RUNTIME_STOPPED = 1, RUNTIME_PLAYING = 2, RUNTIME_PAUSING = 3, RUNTIME_PAUSED = 4,
  RUNTIME_RESUMING = 5
};
const char* robot_mode_name(std::int32_t mode);
const char* safety_mode_name(std::int32_t mode);
const char* runtime_state_name(std::uint32_t state);

// Big-endian writer / reader of the fields above.
class Writer {
 public:
  Writer& u8(std::uint8_t v);
  Writer& u16(std::uint16_t v);
  Writer& u32(std::uint32_t v);
  Writer& i32(std::int32_t v) { return u32(static_cast<std::uint32_t>(v)); }
  Writer& u64(std::uint64_t v);
  Writer& f64(double v);
  Writer& bytes(const std::string& s);
  const std::string& data() const { return data_; }

 private:
  std::string data_;
};

class Reader {
 public:
  explicit Reader(std::string data, std::size_t offset = 0) : data_(std::move(data)), at_(offset) {}
  std::uint8_t u8();
  std::uint16_t u16();
  std::uint32_t u32();
  std::int32_t i32() { return static_cast<std::int32_t>(u32()); }
  std::uint64_t u64();
  double f64();
  std::string bytes(std::size_t n);
  std::string rest();
  std::size_t left() const { return data_.size() - at_; }

 private:
  void need(std::size_t n) const;
  std::string data_;  // a copy: readers are made from temporaries
  std::size_t at_;
};

// An RTDE package: header + payload.
std::string rtde_package(std::uint8_t type, const std::string& payload);

// The output variables the driver asks for, in recipe order, and their RTDE types.
struct RtdeVariable {
  const char* name;
  const char* type;  // VECTOR6D, DOUBLE, INT32, UINT32
};
const std::vector<RtdeVariable>& rtde_variables();
// Known RTDE type name of a variable (the emulator's table), "" when unknown.
std::string rtde_type_of(const std::string& name);

// One decoded data package (the variables of rtde_variables()).
struct RtdeState {
  double timestamp_s = 0;
  std::array<double, 6> actual_tcp_pose{};   // m, rotation vector
  std::array<double, 6> actual_q{};          // rad
  std::array<double, 6> actual_tcp_force{};  // N, Nm (base frame)
  std::int32_t robot_mode = 0;
  std::int32_t safety_mode = 0;
  std::uint32_t runtime_state = 0;
};
std::string encode_state(std::uint8_t recipe_id, const RtdeState& state);
RtdeState decode_state(const std::string& payload);  // payload after the recipe id

// A secondary-interface robot message package (type 20).
struct RobotMessage {
  std::uint8_t message_type = 0;   // 3 version, 6 error code, 10 runtime exception
  std::uint64_t timestamp_us = 0;
  std::int32_t line = 0, column = 0;  // runtime exception
  std::int32_t code = 0, argument = 0, report_level = 0;  // error code
  std::string text;                 // runtime exception / error code text; version: "project major.minor.bugfix.build"
};
std::string encode_robot_message(const RobotMessage& message);
// Decodes one package from the stream (int32 length, uint8 type, ...): returns false until `buffer`
// holds a whole package; removes it from buffer. `message` is set only for type-20 packages of the message
// types above (is_message says so).
bool next_secondary_package(std::string& buffer, RobotMessage& message, bool& is_message);

}  // namespace deflash::controller::ur
