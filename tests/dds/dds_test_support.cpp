#include "dds_test_support.hpp"

#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <string>

namespace deflash::dds::test {
namespace {

std::string source_dir() {
  if (const char* dir = std::getenv("DEFLASH_SOURCE_DIR"); dir != nullptr && *dir != '\0') return dir;
  return DEFLASH_DDS_TEST_SOURCE_DIR;
}

std::string process_tag() { return "deflash-test-" + std::to_string(static_cast<long>(getpid())); }

}  // namespace

dds_domainid_t unique_domain_id() {
  static std::atomic<unsigned> counter{0};
  // pid * 8 keeps consecutive pids (ctest -j starts them close together) apart for their first 8 domains.
  const unsigned long slot = static_cast<unsigned long>(getpid()) * 8UL + counter.fetch_add(1);
  return static_cast<dds_domainid_t>(100UL + slot % 128UL);
}

std::string loopback_config() {
  return config_file_uri(source_dir() + "/deploy/cyclonedds/loopback.xml") + ",<Discovery><Tag>" + process_tag() +
         "</Tag></Discovery>";
}

std::string loopback_config_as(dds_domainid_t network_domain) {
  return loopback_config() + ",<Discovery><ExternalDomainId>" + std::to_string(network_domain) +
         "</ExternalDomainId></Discovery>";
}

}  // namespace deflash::dds::test
