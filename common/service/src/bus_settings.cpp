#include "deflash/service/bus_settings.hpp"

#include <cstdlib>
#include <fstream>
#include <map>

#include "deflash/core/error.hpp"
#include "deflash/dds/security.hpp"

namespace deflash::service {
namespace fs = std::filesystem;
namespace {

// KEY=value lines as deploy/cell writes them (values single-quoted when they need it).
std::map<std::string, std::string> read_key_values(const fs::path& file) {
  std::map<std::string, std::string> values;
  std::ifstream in(file);
  std::string line;
  while (std::getline(in, line)) {
    const auto eq = line.find('=');
    if (line.empty() || line[0] == '#' || eq == std::string::npos) continue;
    std::string value = line.substr(eq + 1);
    if (value.size() >= 2 && value.front() == '\'' && value.back() == '\'') {
      std::string unquoted;
      // Shell single quoting: '...' with ' written as '\''.
      for (std::size_t i = 1; i + 1 < value.size(); ++i) {
        if (value.compare(i, 4, "'\\''") == 0) {
          unquoted += '\'';
          i += 3;
        } else {
          unquoted += value[i];
        }
      }
      value = unquoted;
    }
    values[line.substr(0, eq)] = value;
  }
  return values;
}

}  // namespace

BusSettings find_bus(const std::string& flag_config, int flag_domain, const fs::path& checkout_dir) {
  BusSettings bus;
  bus.domain = flag_domain;
  if (!flag_config.empty()) {
    bus.config = flag_config;
    bus.source = "--bus-config";
  } else if (const char* uri = std::getenv("CYCLONEDDS_URI"); uri && *uri) {
    bus.config = uri;
    bus.source = "$CYCLONEDDS_URI";
  } else {
    const char* cell_dir = std::getenv("DEFLASH_CELL_DIR");
    const fs::path bus_file = (cell_dir && *cell_dir ? fs::path(cell_dir) : checkout_dir / ".cell") / "bus";
    require(fs::exists(bus_file), "no bus configuration: no cell is running from this checkout (" + bus_file.string() +
                                      " is missing; start one with deploy/cell up), and neither --bus-config nor "
                                      "$CYCLONEDDS_URI is set");
    const auto values = read_key_values(bus_file);
    require(values.count("CYCLONEDDS_URI"), bus_file.string() + ": has no CYCLONEDDS_URI line");
    bus.config = values.at("CYCLONEDDS_URI");
    if (bus.domain < 0 && values.count("DEFLASH_DOMAIN")) bus.domain = std::stoi(values.at("DEFLASH_DOMAIN"));
    bus.source = bus_file.string();
    if (values.count("DEFLASH_SECURITY")) bus.security = values.at("DEFLASH_SECURITY");
  }
  if (const char* security = std::getenv("DEFLASH_SECURITY"); bus.security.empty() && security) bus.security = security;
  if (const char* identity = std::getenv("DEFLASH_IDENTITY"); identity) bus.identity = identity;
  if (bus.domain < 0) {
    const char* domain = std::getenv("DEFLASH_DOMAIN");
    bus.domain = domain && *domain ? std::stoi(domain) : 0;
  }
  return bus;
}

dds::Qos checked_security_qos(const std::string& site, const std::string& identity) {
  const dds::SecurityFiles files = dds::site_identity(site, identity);
  dds::check_security_files(files);
  return dds::security_qos(files);
}

namespace {
dds::Participant join(const dds::Domain& domain, const BusSettings& settings, const std::string& default_identity) {
  if (settings.security.empty()) return dds::Participant(domain.id());
  const std::string identity = settings.identity.empty() ? default_identity : settings.identity;
  require(!identity.empty(), "the bus (" + settings.source + ") is secured with DDS Security (" + settings.security +
                                 ") and this tool has no identity of its own: set DEFLASH_IDENTITY to one of the "
                                 "site's identities allowed to do what it does (docs/security.md)");
  const dds::Qos qos = checked_security_qos(settings.security, identity);
  return dds::Participant(domain.id(), &qos);
}
}  // namespace

BusConnection::BusConnection(const BusSettings& settings, const std::string& default_identity)
    : domain(settings.domain, settings.config), participant(join(domain, settings, default_identity)) {}

}  // namespace deflash::service
