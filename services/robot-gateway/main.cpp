// robot-gateway: turns each validated grinding path into an ABB RAPID module in the robot's frame (through
// the configured scanner-to-robot calibration), writes it to the program directory and publishes it.
// It refuses a path whose registration or validation did not pass its gate, whatever the stage before says.
#include <filesystem>

#include "deflash/core/error.hpp"
#include "deflash/core/format.hpp"
#include "deflash/io/file.hpp"
#include "deflash/service/job_inputs.hpp"
#include "deflash/service/messages.hpp"
#include "deflash/service/service_main.hpp"

namespace fs = std::filesystem;
using namespace deflash;
using namespace deflash::service;

namespace {

struct PathInput {
  JobInfo job;
  bool registration_accepted = false;
  bool has_path = false;
  std::string note;
  pipeline::PathReport path;
  bool validation_passed = false;
  double validation_limit_mm = 0;
  Eigen::Vector3d axis_scan, axis_point_scan;
};

PathInput copy_path(const deflash_bus_GrindingPath& m) {
  PathInput input;
  input.job = job_info(m.job_id, m.job);
  input.registration_accepted = m.registration_accepted;
  input.has_path = m.has_path;
  input.note = dds::unbounded_view(m.note);
  if (m.has_path) input.path = path_of(m);
  input.validation_passed = m.validation_passed;
  input.validation_limit_mm = m.validation_limit_mm;
  input.axis_scan = vector_of(m.part_axis_scan);
  input.axis_point_scan = vector_of(m.axis_point_scan);
  return input;
}

// A job id as a file name: anything but letters, digits, '-', '_' and '.' becomes '_'.
std::string file_name_of(const std::string& job_id) {
  std::string name;
  for (unsigned char c : job_id) name += std::isalnum(c) || c == '-' || c == '_' || c == '.' ? char(c) : '_';
  return name.empty() || name[0] == '.' ? "_" + name : name;
}

class RobotGateway final : public StageHandler {
 public:
  RobotGateway(ServiceContext& context, robot::Calibration calibration, fs::path program_dir)
      : context_(context),
        base_options_(read_pipeline_options(context.config)),
        calibration_(std::move(calibration)),
        program_dir_(std::move(program_dir)),
        paths_(context.participant, dds::qos::stage_results(), copy_path),
        programs_(context.participant, dds::qos::stage_results(), context.service.retention_jobs),
        executions_(context.participant, dds::qos::stage_results(), context.service.retention_jobs) {}

  void poll(std::chrono::milliseconds timeout, std::vector<std::string>& arrived) override { paths_.poll(timeout, arrived); }
  void forget(const std::string& job_id) override { paths_.forget(job_id); }

  Outcome process(const std::string& job_id, const std::function<void(float, const std::string&)>&) override {
    const Received<PathInput>* received = paths_.find(job_id);
    if (!received) return {false, "the grinding path is gone", {}};
    if (!received->error.empty()) return {false, "unreadable grinding path: " + received->error, {}};
    const PathInput& input = received->input;
    if (!input.registration_accepted) return {false, "refused: the scan's registration did not pass its gate", {}};
    if (!input.has_path) return {true, "nothing to grind, no program: " + input.note, {}};
    if (!input.validation_passed)
      return {false, "refused: the path's E_max of " + format_fixed(input.path.validation.e_max_mm, 4) +
                         " mm exceeds the validation limit of " + format_number(input.validation_limit_mm) + " mm", {}};
    auto program = std::make_shared<pipeline::RobotProgram>();
    fs::path file;
    pipeline::PipelineOptions options;
    try {
      options = input.job.parameters.empty() ? base_options_ : pipeline::with_parameters(base_options_, input.job.parameters);
      *program = pipeline::robot_program(curve_of(input.path), input.axis_scan, input.axis_point_scan, calibration_,
                                         options, job_id);
      file = program_dir_ / (file_name_of(job_id) + ".mod");
    } catch (const std::exception& e) {
      return {false, std::string("no robot program: ") + e.what(), {}};
    }
    const std::string summary = std::to_string(program->rapid.target_count) + " targets at " +
                                format_fixed(program->tool_path.spacing_mm, 2) + " mm, " + file.string();
    auto publish = [this, &input, program, file, job_id, options]() {
      io::write_file_atomically(file, program->rapid.module_text);
      dds::Borrowed kept;
      deflash_bus_RobotProgram message{};
      dds::copy_bounded(message.job_id, job_id, "RobotProgram.job_id");
      dds::copy_bounded(message.cell_id, input.job.cell_id, "RobotProgram.cell_id");
      dds::copy_bounded(message.language, "ABB RAPID", "RobotProgram.language");
      dds::copy_bounded(message.module_name, options.rapid.module_name, "RobotProgram.module_name");
      dds::borrow(message.program, program->rapid.module_text);
      dds::borrow(message.program_file, kept.keep(file.string()));
      dds::borrow(message.calibration_id, calibration_.id);
      const bool base = calibration_.T_workobject_to_base.isIdentity(0);
      dds::copy_bounded(message.frame, base ? "robot_base" : "workobject", "RobotProgram.frame");
      message.target_count = static_cast<std::uint32_t>(program->rapid.target_count);
      message.spacing_mm = program->tool_path.spacing_mm;
      message.speed_mm_s = options.rapid.speed_mm_s;
      message.zone_mm = options.rapid.zone_mm;
      programs_.write(message);

      deflash_bus_ExecutionReport execution{};
      dds::copy_bounded(execution.job_id, job_id, "ExecutionReport.job_id");
      execution.state = deflash_bus_EXECUTION_STATE_PROGRAM_READY;
      dds::borrow(execution.message, kept.keep("program written to " + file.string() +
                                               "; no controller connection is configured, so it is not run from here"));
      dds::copy_bounded(execution.worker_id, context_.worker_id, "ExecutionReport.worker_id");
      execution.updated_at_ns = now_ns();
      executions_.write(execution);
    };
    return {true, summary, publish};
  }

 private:
  ServiceContext& context_;
  pipeline::PipelineOptions base_options_;
  robot::Calibration calibration_;
  fs::path program_dir_;
  JobInputs<deflash_bus_GrindingPath, PathInput> paths_;
  ResultWriter<deflash_bus_RobotProgram> programs_;
  ResultWriter<deflash_bus_ExecutionReport> executions_;
};

}  // namespace

int main(int argc, char** argv) {
  std::string calibration_flag, program_dir_flag;
  ServiceDefinition definition;
  definition.stage = deflash_bus_STAGE_ROBOT_GATEWAY;
  definition.name = "robot-gateway";
  definition.description = "deflash robot-gateway: ABB RAPID modules of validated grinding paths, in the robot's frame";
  definition.add_flags = [&](CLI::App& app) {
    app.add_option("--calibration", calibration_flag, "scanner-to-robot calibration (YAML)");
    app.add_option("--program-dir", program_dir_flag, "directory the RAPID modules are written to");
  };
  definition.make_handler = [&](ServiceContext& context) -> std::unique_ptr<StageHandler> {
    pipeline::YamlSection section = context.config.section("robot_gateway");
    std::string calibration_file, program_dir;
    section.read("calibration", calibration_file);
    section.read("program_dir", program_dir);
    section.reject_unknown();
    if (!calibration_flag.empty()) calibration_file = calibration_flag;
    if (!program_dir_flag.empty()) program_dir = program_dir_flag;
    require(!calibration_file.empty(), "no scanner-to-robot calibration: pass --calibration FILE or set "
                                       "robot_gateway.calibration (deploy/config/calibration.example.yaml)");
    require(!program_dir.empty(), "no program directory: pass --program-dir DIR or set robot_gateway.program_dir");
    robot::Calibration calibration = robot::load_calibration(calibration_file);
    std::error_code error;
    fs::create_directories(program_dir, error);
    require(!error && fs::is_directory(program_dir), "program directory " + program_dir + ": cannot create it");
    context.log.info("", "calibration '" + calibration.id + "' from " + calibration_file + "; programs to " + program_dir);
    return std::make_unique<RobotGateway>(context, std::move(calibration), fs::path(program_dir));
  };
  return service_main(argc, argv, definition);
}
