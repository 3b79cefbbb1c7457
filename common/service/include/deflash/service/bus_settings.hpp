#pragma once
// Where the command-line tools (deflashctl, the audit recorder, replay) find the bus: --bus-config/--domain,
// else $CYCLONEDDS_URI (and $DEFLASH_DOMAIN), else the cell started from the checkout (deploy/cell writes
// <checkout>/.cell/bus; $DEFLASH_CELL_DIR points at another state directory).
#include <filesystem>
#include <string>

#include "deflash/dds/entity.hpp"

namespace deflash::service {

struct BusSettings {
  std::string config;  // Cyclone configuration URI
  int domain = -1;
  std::string source;  // where they came from, for messages
};

// Throws Error naming what is missing when there is no bus configuration anywhere.
BusSettings find_bus(const std::string& flag_config, int flag_domain, const std::filesystem::path& checkout_dir);

// One bus connection for a tool's lifetime.
struct BusConnection {
  explicit BusConnection(const BusSettings& settings)
      : domain(settings.domain, settings.config), participant(domain.id()) {}
  dds::Domain domain;
  dds::Participant participant;
};

}  // namespace deflash::service
