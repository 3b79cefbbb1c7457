#pragma once
// What every DDS test needs: its own domain and the shipped loopback configuration.
#include <dds/dds.h>

#include <chrono>
#include <string>

#include "deflash/dds/entity.hpp"

namespace deflash::dds::test {

// A domain id no other test process uses at the same time: derived from the pid and a per-process counter,
// in 100..227 (the shipped config allows 0..231). Every call gives a new one, so consecutive tests in one
// process do not see each other's leftovers either.
dds_domainid_t unique_domain_id();

// deploy/cyclonedds/loopback.xml (found through DEFLASH_SOURCE_DIR), plus a discovery tag unique to this
// process: should two processes ever land on the same domain id, they still ignore each other.
std::string loopback_config();

// loopback_config() for a domain that appears on the network as `network_domain`: two such Domains in one
// process talk over real UDP on 127.0.0.1 (with fragmentation), as two processes would.
std::string loopback_config_as(dds_domainid_t network_domain);

// A Domain with loopback_config() and a participant in it.
struct LoopbackParticipant {
  LoopbackParticipant() : domain(unique_domain_id(), loopback_config()), participant(domain.id()) {}
  Domain domain;
  Participant participant;
};

// Two domains of this process that meet on the network as one (loopback_config_as): what they exchange
// goes through UDP on 127.0.0.1, fragmented and reassembled, as between two processes.
struct TwoProcesses {
  TwoProcesses()
      : network_domain(unique_domain_id()),
        first_domain(unique_domain_id(), loopback_config_as(network_domain)),
        second_domain(unique_domain_id(), loopback_config_as(network_domain)),
        first(first_domain.id()),
        second(second_domain.id()) {}
  dds_domainid_t network_domain;
  Domain first_domain;
  Domain second_domain;
  Participant first;
  Participant second;
};

inline constexpr std::chrono::seconds kMatchTimeout{10};

}  // namespace deflash::dds::test
