#pragma once
// The bus contract as data: every topic, its type and its QoS presets. Tools that handle every topic alike
// (the audit recorder, replay) iterate it instead of naming each type; a topic added to the contract is
// added here (next to its TopicDescriptor in bus_types.hpp) and is recorded from then on.
#include <dds/dds.h>

#include <string>
#include <string_view>
#include <vector>

#include "deflash/dds/qos.hpp"

namespace deflash::dds {

struct TopicEntry {
  std::string name;                           // e.g. "deflash_job_status"
  std::string type_name;                      // fully qualified IDL name, e.g. "deflash::bus::JobStatus"
  const dds_topic_descriptor_t* descriptor;   // idlc's
  Qos writer_qos;                             // the preset the bus's writers of this topic use
  Qos reader_qos;                             // the preset its readers use (matches every such writer)
};

// Every topic of the bus contract, in a fixed order.
const std::vector<TopicEntry>& bus_topics();

// The entry named `topic_name`, or nullptr.
const TopicEntry* find_bus_topic(std::string_view topic_name);

// A description of the policies a QoS sets, e.g. {"reliability", "reliable, max_blocking_time 5 s"},
// {"durability", "transient_local"}, {"history", "keep_last 1"}: what recordings keep as a channel's QoS.
std::vector<std::pair<std::string, std::string>> describe(const Qos& qos);

}  // namespace deflash::dds
