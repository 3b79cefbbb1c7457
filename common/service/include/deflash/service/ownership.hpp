#pragma once
// The decisions of the stage loop, as pure functions of what an instance knows (no bus): who owns a job,
// whether a result still counts, which job inputs are duplicates. run_stage_loop (stage.hpp) applies them.
#include <cstddef>
#include <deque>
#include <functional>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "deflash/service/status_board.hpp"

namespace deflash::service {

enum class JobOwner {
  Finished,         // some instance reported the job DONE or FAILED at this stage (or a later stage has it)
  ThisInstance,     // run it here
  AnotherInstance,  // leave it: another live instance claimed it, or it is another member's by rendezvous
};

// The owner of a pending job, seen from instance `self`: finished once any final report of this stage is
// known; else the instance that claimed it (RUNNING) while that instance is live; else the rendezvous owner
// among the stage's READY members. `is_live` tells whether an instance is still a member (its heartbeat's
// liveliness lease has not run out): a dead instance's claim no longer counts, so its jobs move to their
// rendezvous owners among the others.
JobOwner owner_of(const std::string& job_id, const std::optional<StatusEntry>& latest, const std::string& self,
                  const std::vector<std::string>& ready_members,
                  const std::function<bool(const std::string& worker_id)>& is_live);

// Whether a result this instance just computed is to be dropped: another instance reported the job
// finished while this one worked on it (their views of the members differed for a moment).
bool finished_elsewhere(const std::optional<StatusEntry>& latest, const std::string& self);

// Job ids this instance has seen finished, so that a late duplicate input (an upstream instance that took
// a job over publishes it again) does not run the job twice. Bounded: the oldest ids fall out.
class RecentlyFinished {
 public:
  explicit RecentlyFinished(std::size_t capacity = 8192) : capacity_(capacity < 1 ? 1 : capacity) {}
  void add(const std::string& job_id);
  bool contains(const std::string& job_id) const { return ids_.count(job_id) != 0; }

 private:
  std::size_t capacity_;
  std::set<std::string> ids_;
  std::deque<std::string> order_;
};

}  // namespace deflash::service
