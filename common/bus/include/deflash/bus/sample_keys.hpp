#pragma once
// What a serialized bus sample belongs to, for tools that select recorded samples by job (audit, replay)
// without a case per type of their own.
#include <cstdint>
#include <string>
#include <vector>

namespace deflash::bus {

struct SampleKeys {
  std::string job_id;    // empty: a sample of no job (heartbeats, reference models)
  std::string model_id;  // the reference model it is or names; empty if none
};

// Decodes the sample (CDR as on the wire) of deflash topic `topic`. Throws deflash::Error for an unknown
// topic or bytes that are not a valid sample of its type.
SampleKeys keys_of(const std::string& topic, const std::vector<std::uint8_t>& cdr);

}  // namespace deflash::bus
