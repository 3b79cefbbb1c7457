#pragma once
// Where the command-line tools (deflashctl, the audit recorder, replay) find the bus: --bus-config/--domain,
// else $CYCLONEDDS_URI (and $DEFLASH_DOMAIN), else the cell started from the checkout (deploy/cell writes
// <checkout>/.cell/bus; $DEFLASH_CELL_DIR points at another state directory). A secure cell's bus file also
// names its DDS Security site (DEFLASH_SECURITY), and each tool joins with its own identity of that site.
#include <filesystem>
#include <string>

#include "deflash/dds/entity.hpp"

namespace deflash::service {

struct BusSettings {
  std::string config;  // Cyclone configuration URI
  int domain = -1;
  std::string source;  // where they came from, for messages
  // DDS Security: the site directory (deploy/security init), from $DEFLASH_SECURITY or the bus file;
  // empty: no security. identity: $DEFLASH_IDENTITY, else the tool's own (BusConnection).
  std::string security;
  std::string identity;
};

// The participant QoS of `identity` of the DDS Security site, after checking its files
// (dds::check_security_files): throws Error naming the file and the problem, e.g. an expired certificate.
dds::Qos checked_security_qos(const std::string& site, const std::string& identity);

// Throws Error naming what is missing when there is no bus configuration anywhere.
BusSettings find_bus(const std::string& flag_config, int flag_domain, const std::filesystem::path& checkout_dir);

// One bus connection for a tool's lifetime. On a secure bus the participant uses settings.identity, else
// `default_identity` (deflashctl: the MES client's, the recorder: its own); none at all is an error.
struct BusConnection {
  explicit BusConnection(const BusSettings& settings, const std::string& default_identity = {});
  dds::Domain domain;
  dds::Participant participant;
};

}  // namespace deflash::service
