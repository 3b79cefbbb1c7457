#pragma once
// Between the bus and the job store (deflash::jobstore): what arrives is kept, as it travelled (CDR); what a
// restarted or replaced process needs is put back on the bus from the store's own transient-local writers.
#include <atomic>
#include <chrono>
#include <functional>
#include <memory>
#include <string>

#include "deflash/dds/entity.hpp"
#include "deflash/jobstore/job_store.hpp"
#include "deflash/service/log.hpp"

namespace deflash::jobstore {

struct BridgeOptions {
  Retention retention;
  std::chrono::milliseconds poll{20};
};

// Runs until `stop`: persists requests (then acknowledges them with a QUEUED report at acquisition by this
// worker), stage results, reference models and reports; on start and whenever a service instance leaves
// the bus, writes what the unfinished jobs need to continue and what the finished ones need to stay readable.
// `on_ready` runs once everything kept has been put back on the bus.
void run_bridge(const dds::Participant& participant, JobStore& store, const std::string& worker_id,
                service::Log& log, const std::atomic<bool>& stop, const BridgeOptions& options,
                const std::function<void()>& on_ready);

}  // namespace deflash::jobstore
