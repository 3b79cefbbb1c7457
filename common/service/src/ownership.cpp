#include "deflash/service/ownership.hpp"

#include "deflash/service/membership.hpp"

namespace deflash::service {

JobOwner owner_of(const std::string& job_id, const std::optional<StatusEntry>& latest, const std::string& self,
                  const std::vector<std::string>& ready_members,
                  const std::function<bool(const std::string& worker_id)>& is_live) {
  if (latest && is_final(latest->state)) return JobOwner::Finished;
  const bool claimed_elsewhere = latest && latest->state == deflash_bus_JOB_STATE_RUNNING &&
                                 latest->worker_id != self && is_live(latest->worker_id);
  if (claimed_elsewhere) return JobOwner::AnotherInstance;
  return rendezvous_owner(job_id, ready_members) == self ? JobOwner::ThisInstance : JobOwner::AnotherInstance;
}

bool finished_elsewhere(const std::optional<StatusEntry>& latest, const std::string& self) {
  return latest && is_final(latest->state) && latest->worker_id != self;
}

void RecentlyFinished::add(const std::string& job_id) {
  if (!ids_.insert(job_id).second) return;
  order_.push_back(job_id);
  if (order_.size() > capacity_) {
    ids_.erase(order_.front());
    order_.pop_front();
  }
}

}  // namespace deflash::service
