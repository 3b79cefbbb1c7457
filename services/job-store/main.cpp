// job-store: the cell's durable memory of its jobs. Every job request is committed to a SQLite file (WAL)
// before it is acknowledged; the stages' results and reports are kept beside it; on start, and whenever a
// service instance leaves the bus, the store puts back what the unfinished jobs need to continue from their
// last finished stage and what the finished ones need to stay readable (store_bridge.hpp).
//
//   deflash-job-store --store FILE [--retention-jobs N] [--retention-days D] [--domain ID] [--bus-config URI]
//                     [--name NAME] [--ready-file FILE]
//
// Exit codes as the stage services: 0 after SIGTERM/SIGINT, 2 for a broken command line or a store file
// that cannot be used (the reason, naming the file, on stderr), 1 otherwise.
#include <unistd.h>

#include <cstdlib>
#include <iostream>

#include <CLI/CLI.hpp>

#include "deflash/core/error.hpp"
#include "deflash/io/file.hpp"
#include "deflash/jobstore/job_store.hpp"
#include "deflash/service/bus_settings.hpp"
#include "deflash/service/log.hpp"
#include "deflash/service/membership.hpp"
#include "deflash/service/service_main.hpp"
#include "store_bridge.hpp"

using namespace deflash;

int main(int argc, char** argv) {
  CLI::App app{"deflash job-store: persists every job request before it is acknowledged and resumes unfinished jobs after restarts",
               "deflash-job-store"};
  std::string store_file, bus_config, name, ready_file, security, identity;
  int domain = -1;
  std::size_t retention_jobs = 64;
  double retention_days = 7;
  app.add_option("--store", store_file, "the SQLite store file (created when missing)")->required();
  app.add_option("--retention-jobs", retention_jobs, "finished jobs kept readable (default 64)")->check(CLI::Range(1, 100000));
  app.add_option("--retention-days", retention_days, "days a finished job stays readable (default 7)")->check(CLI::Range(0.001, 3650.0));
  app.add_option("--domain", domain, "DDS domain id (default: the bus configuration's, else 0)")->check(CLI::Range(0, 231));
  app.add_option("--bus-config", bus_config, "Cyclone DDS configuration URI (default: $CYCLONEDDS_URI)");
  app.add_option("--name", name, "instance name; the bus id is <name>:<pid> (default job-store@<host>)");
  app.add_option("--ready-file", ready_file, "file written once the store has put its jobs back on the bus, removed when it exits");
  app.add_option("--security", security,
                 "DDS Security site directory made by deploy/security init (default: $DEFLASH_SECURITY; none: no security)");
  app.add_option("--identity", identity, "identity of the site to join as (default: $DEFLASH_IDENTITY, else job-store)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;
  }
  if (name.empty()) name = "job-store@" + service::host_name();
  name += ":" + std::to_string(getpid());
  service::Log log(name);
  const std::atomic<bool>& stop = service::stop_on_signals();

  std::unique_ptr<jobstore::JobStore> store;
  std::unique_ptr<dds::Domain> bus_domain;
  std::unique_ptr<dds::Participant> participant;
  try {
    store = std::make_unique<jobstore::JobStore>(store_file);
    if (bus_config.empty()) {
      const char* uri = std::getenv("CYCLONEDDS_URI");
      require(uri && *uri, "no bus configuration: pass --bus-config URI or set CYCLONEDDS_URI (see deploy/cyclonedds/)");
    } else {
      bus_domain = std::make_unique<dds::Domain>(domain < 0 ? 0 : domain, bus_config);
    }
    if (const char* env = std::getenv("DEFLASH_SECURITY"); security.empty() && env) security = env;
    if (const char* env = std::getenv("DEFLASH_IDENTITY"); identity.empty() && env && *env) identity = env;
    if (identity.empty()) identity = "job-store";
    std::unique_ptr<dds::Qos> participant_qos;
    // Checked here, because Cyclone refuses an expired or tampered file without saying which or why.
    if (!security.empty()) participant_qos = std::make_unique<dds::Qos>(service::checked_security_qos(security, identity));
    participant = std::make_unique<dds::Participant>(
        bus_domain ? bus_domain->id() : (domain < 0 ? DDS_DOMAIN_DEFAULT : dds_domainid_t(domain)),
        participant_qos.get());
  } catch (const std::exception& e) {
    std::cerr << "deflash-job-store: " << e.what() << "\n";
    return 2;
  }

  int exit_code = 0;
  try {
    // Announced as a member of the acquisition stage (the front door of the cell) that never becomes READY:
    // clients see that the cell has a store, and no stage ever gives it a job.
    service::Membership presence(*participant, name, deflash_bus_STAGE_ACQUISITION, service::MembershipOptions{});
    jobstore::BridgeOptions options;
    options.retention.jobs = retention_jobs;
    options.retention.age = std::chrono::seconds(static_cast<long long>(retention_days * 86400));
    log.info("", "joined domain " + std::to_string(participant->domain_id()) + " with the store " + store_file);
    jobstore::run_bridge(*participant, *store, name, log, stop, options, [&] {
      if (!ready_file.empty()) io::write_file_atomically(ready_file, std::to_string(getpid()) + "\n");
      log.info("", "ready");
    });
  } catch (const std::exception& e) {
    log.error("", std::string("stopped: ") + e.what());
    exit_code = 1;
  }
  if (!ready_file.empty()) {
    std::error_code ignored;
    std::filesystem::remove(ready_file, ignored);
  }
  log.info("", "stopped");
  return exit_code;
}
