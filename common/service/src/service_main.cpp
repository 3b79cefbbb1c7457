#include "deflash/service/service_main.hpp"

#include <signal.h>
#include <unistd.h>

#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>

#include "deflash/core/error.hpp"
#include "deflash/io/file.hpp"
#include "deflash/service/bus_settings.hpp"
#include "deflash/service/status_board.hpp"

namespace deflash::service {
namespace {

std::atomic<bool> g_stop{false};

extern "C" void on_stop_signal(int) { g_stop = true; }


}  // namespace

const std::atomic<bool>& stop_on_signals() {
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGTERM, &action, nullptr);
  sigaction(SIGINT, &action, nullptr);
  return g_stop;
}

namespace {

ServiceOptions read_service_options(pipeline::YamlSection s) {
  ServiceOptions o;
  int heartbeat_ms = int(o.membership.heartbeat_period.count()), lease_ms = int(o.membership.lease.count());
  int reference_timeout_s = int(o.reference_timeout.count() / 1000), settle_ms = int(o.loop.settle.count());
  s.read("heartbeat_period_ms", heartbeat_ms);
  s.read("lease_ms", lease_ms);
  s.read("retention_jobs", o.retention_jobs);
  s.read("reference_timeout_s", reference_timeout_s);
  s.read("settle_ms", settle_ms);
  s.reject_unknown();
  require(heartbeat_ms >= 50 && heartbeat_ms <= 60000, s.path() + ".heartbeat_period_ms: " +
                                                           std::to_string(heartbeat_ms) + " ms is outside 50..60000");
  require(lease_ms >= 2 * heartbeat_ms && lease_ms <= 600000,
          s.path() + ".lease_ms: " + std::to_string(lease_ms) + " ms must be at least twice the heartbeat period and <= 600000");
  require(o.retention_jobs >= 1 && o.retention_jobs <= 100000,
          s.path() + ".retention_jobs: " + std::to_string(o.retention_jobs) + " is outside 1..100000");
  require(reference_timeout_s >= 1 && reference_timeout_s <= 3600,
          s.path() + ".reference_timeout_s: " + std::to_string(reference_timeout_s) + " s is outside 1..3600");
  require(settle_ms >= 0 && settle_ms <= 60000, s.path() + ".settle_ms: " + std::to_string(settle_ms) + " ms is outside 0..60000");
  o.membership.heartbeat_period = std::chrono::milliseconds(heartbeat_ms);
  o.membership.lease = std::chrono::milliseconds(lease_ms);
  o.reference_timeout = std::chrono::milliseconds(1000LL * reference_timeout_s);
  o.loop.settle = std::chrono::milliseconds(settle_ms);
  return o;
}

YAML::Node load_yaml(const std::string& file) {
  if (file.empty()) return YAML::Node();
  std::ifstream in(file);
  require(bool(in), file + ": cannot open the configuration file");
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return YAML::Load(text.str());
  } catch (const YAML::Exception& e) {
    throw Error(file + ": not valid YAML: " + e.what());
  }
}

}  // namespace

const char* stage_name(deflash_bus_Stage stage) {
  switch (stage) {
    case deflash_bus_STAGE_ACQUISITION: return "acquisition";
    case deflash_bus_STAGE_REGISTRATION: return "registration";
    case deflash_bus_STAGE_SEGMENTATION: return "segmentation";
    case deflash_bus_STAGE_PATHFIT: return "pathfit";
    case deflash_bus_STAGE_ROBOT_GATEWAY: return "robot-gateway";
  }
  return "unknown";
}

const char* state_name(deflash_bus_JobState state) {
  switch (state) {
    case deflash_bus_JOB_STATE_QUEUED: return "queued";
    case deflash_bus_JOB_STATE_RUNNING: return "running";
    case deflash_bus_JOB_STATE_DONE: return "done";
    case deflash_bus_JOB_STATE_FAILED: return "failed";
  }
  return "unknown";
}

const char* execution_state_name(deflash_bus_ExecutionState state) {
  switch (state) {
    case deflash_bus_EXECUTION_STATE_PROGRAM_READY: return "waiting";
    case deflash_bus_EXECUTION_STATE_UPLOADED: return "uploaded";
    case deflash_bus_EXECUTION_STATE_RUNNING: return "running";
    case deflash_bus_EXECUTION_STATE_COMPLETED: return "finished";
    case deflash_bus_EXECUTION_STATE_ABORTED: return "aborted";
    case deflash_bus_EXECUTION_STATE_FAILED: return "failed";
    case deflash_bus_EXECUTION_STATE_REFUSED: return "refused";
  }
  return "unknown";
}

pipeline::PipelineOptions read_pipeline_options(pipeline::YamlSection& config) {
  const YAML::Node node = config.node("pipeline");
  pipeline::PipelineOptions options;
  if (node && !node.IsNull()) options = pipeline::parse_options(YAML::Dump(node), config.path() + ".pipeline");
  pipeline::validate(options);
  return options;
}

int service_main(int argc, char** argv, const ServiceDefinition& definition) {
  CLI::App app{definition.description, "deflash-" + definition.name};
  std::string config_file, bus_config, name, ready_file, security, identity;
  int domain = -1;
  app.add_option("--config", config_file, "YAML configuration file (deploy/config/" + definition.name + ".example.yaml)")
      ->check(CLI::ExistingFile);
  app.add_option("--domain", domain, "DDS domain id (default: the bus configuration's, else 0)")->check(CLI::Range(0, 231));
  app.add_option("--bus-config", bus_config,
                 "Cyclone DDS configuration URI, e.g. file:///etc/deflash/cyclonedds.xml (default: $CYCLONEDDS_URI)");
  app.add_option("--name", name, "instance name; the bus id is <name>:<pid> (default name: <stage>@<host>)");
  app.add_option("--ready-file", ready_file, "file written once the service takes jobs, removed when it exits");
  app.add_option("--security", security,
                 "DDS Security site directory made by deploy/security init (default: $DEFLASH_SECURITY; none: "
                 "no security)");
  app.add_option("--identity", identity,
                 "the site identity to join as (default: $DEFLASH_IDENTITY, else " + definition.name + ")");
  if (definition.add_flags) definition.add_flags(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }

  // Unique per incarnation: a restarted instance (systemd) must not inherit the claims of the one that died.
  if (name.empty()) name = definition.name + "@" + host_name();
  name += ":" + std::to_string(getpid());
  if (name.size() > 96) {
    std::cerr << "deflash-" << definition.name << ": --name '" << name << "' is longer than 96 characters\n";
    return 2;
  }
  Log log(name);
  (void)stop_on_signals();

  // Configuration first: a broken one ends the service before it joins the bus.
  std::unique_ptr<dds::Domain> bus_domain;
  std::unique_ptr<dds::Participant> participant;
  std::unique_ptr<StageHandler> handler;
  std::unique_ptr<Membership> membership;
  std::unique_ptr<StatusBoard> statuses;
  ServiceOptions service_options;
  // The handler keeps the context (and through it the configuration) for its whole life.
  std::unique_ptr<pipeline::YamlSection> config;
  std::unique_ptr<ServiceContext> context;
  try {
    const YAML::Node root = load_yaml(config_file);
    config = std::make_unique<pipeline::YamlSection>(root, config_file.empty() ? "(defaults)" : config_file,
                                                             "deploy/config/" + definition.name + ".example.yaml");
    service_options = read_service_options(config->section("service"));
    if (bus_config.empty()) {
      const char* uri = std::getenv("CYCLONEDDS_URI");
      require(uri && *uri,
              "no bus configuration: pass --bus-config URI or set CYCLONEDDS_URI (see deploy/cyclonedds/); "
              "without one Cyclone DDS would use every network interface");
    } else {
      bus_domain = std::make_unique<dds::Domain>(domain < 0 ? 0 : domain, bus_config);
    }
    if (const char* env = std::getenv("DEFLASH_SECURITY"); security.empty() && env) security = env;
    if (const char* env = std::getenv("DEFLASH_IDENTITY"); identity.empty() && env && *env) identity = env;
    if (identity.empty()) identity = definition.name;
    std::unique_ptr<dds::Qos> participant_qos;
    if (!security.empty()) {
      // Checked here, because Cyclone refuses an expired or tampered file without saying which or why.
      participant_qos = std::make_unique<dds::Qos>(checked_security_qos(security, identity));
    }
    participant = std::make_unique<dds::Participant>(
        bus_domain ? bus_domain->id() : (domain < 0 ? DDS_DOMAIN_DEFAULT : dds_domainid_t(domain)),
        participant_qos.get());
    context = std::make_unique<ServiceContext>(ServiceContext{*participant, log, g_stop, name, service_options, *config});
    handler = definition.make_handler(*context);
    // One file may serve every service: the sections of the others are theirs to check.
    for (const char* section : {"acquisition", "robot_gateway", "pipeline"}) (void)config->node(section);
    config->reject_unknown();
  } catch (const std::exception& e) {
    std::cerr << "deflash-" << definition.name << ": " << e.what() << "\n";
    return 2;
  }

  int exit_code = 0;
  try {
    membership = std::make_unique<Membership>(*participant, name, definition.stage, service_options.membership);
    statuses = std::make_unique<StatusBoard>(*participant, name, definition.stage, service_options.retention_jobs);
    StageLoopOptions loop = service_options.loop;
    loop.on_ready = [&] {
      if (!ready_file.empty()) io::write_file_atomically(ready_file, std::to_string(getpid()) + "\n");
    };
    log.info("", "joined domain " + std::to_string(participant->domain_id()) + " as " + name +
                     (security.empty() ? std::string() : " (DDS Security: identity " + identity + " of " + security + ")"));
    run_stage_loop(*handler, *membership, *statuses, log, g_stop, loop);
  } catch (const std::exception& e) {
    log.error("", std::string("stopped: ") + e.what());
    exit_code = 1;
  }
  if (!ready_file.empty()) {
    std::error_code ignored;
    std::filesystem::remove(ready_file, ignored);
  }
  statuses.reset();
  membership.reset();
  handler.reset();
  log.info("", "stopped");
  return exit_code;
}

}  // namespace deflash::service
