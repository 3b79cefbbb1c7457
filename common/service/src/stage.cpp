#include "deflash/service/stage.hpp"

#include <algorithm>
#include <exception>
#include <thread>

#include "deflash/core/stopwatch.hpp"
#include "deflash/service/ownership.hpp"

namespace deflash::service {
namespace {

using Clock = std::chrono::steady_clock;

struct PendingJob {
  std::uint64_t arrival = 0;  // order of arrival: the oldest job this instance owns runs first
  bool queued_reported = false;
};

// One instance's loop; run() is run_stage_loop.
class StageLoop {
 public:
  StageLoop(StageHandler& handler, Membership& membership, StatusBoard& statuses, Log& log,
            const std::atomic<bool>& stop, const StageLoopOptions& options)
      : handler_(handler), membership_(membership), statuses_(statuses), log_(log), stop_(stop), options_(options) {}

  void run() {
    const Clock::time_point ready_at = Clock::now() + options_.settle;
    while (!stop_) {
      take_inputs();
      if (membership_.refresh() && ready_) log_.info("", "members of the stage:" + member_list());
      statuses_.refresh();
      if (!ready_ && Clock::now() >= ready_at) become_ready();
      if (!ready_) continue;
      const std::string next = next_job();
      if (next.empty()) continue;
      if (!run_job(next)) break;
    }
    membership_.set_state(deflash_bus_WORKER_STATE_DRAINING);
    log_.info("", "stopping: " + std::to_string(pending_.size()) + " queued job(s) left to the other instances");
  }

 private:
  // Takes the inputs that arrived; a duplicate of a job this stage has finished is dropped at once.
  void take_inputs() {
    arrived_.clear();
    handler_.poll(options_.poll_timeout, arrived_);
    for (const std::string& job_id : arrived_) {
      if (finished_.contains(job_id)) {
        handler_.forget(job_id);
        continue;
      }
      if (pending_.try_emplace(job_id, PendingJob{arrivals_, false}).second) ++arrivals_;
    }
  }

  std::string member_list() const {
    std::string names;
    for (const std::string& member : membership_.ready_members()) names += " " + member;
    return names;
  }

  void become_ready() {
    membership_.set_state(deflash_bus_WORKER_STATE_READY);
    ready_ = true;
    log_.info("", "ready");
    if (options_.on_ready) options_.on_ready();
  }

  // Drops the pending jobs finished elsewhere, reports QUEUED for the new ones this instance owns, and
  // returns the oldest of those (empty: none).
  std::string next_job() {
    const std::vector<std::string> members = membership_.ready_members();
    const std::string& self = membership_.worker_id();
    const auto is_live = [this](const std::string& worker) { return membership_.is_live(worker); };
    std::string next;
    std::uint64_t next_arrival = 0;
    for (auto it = pending_.begin(); it != pending_.end();) {
      const std::string job_id = it->first;
      PendingJob& job = it->second;
      ++it;  // before finish_here() erases the entry
      const auto status = statuses_.latest(job_id);
      const JobOwner owner = owner_of(job_id, status, self, members, is_live);
      if (owner == JobOwner::Finished) {
        finish_here(job_id);
        continue;
      }
      if (owner != JobOwner::ThisInstance) continue;
      if (!job.queued_reported && !(status && status->worker_id == self)) {
        statuses_.report(job_id, deflash_bus_JOB_STATE_QUEUED, 0, "queued");
        job.queued_reported = true;
      }
      if (next.empty() || job.arrival < next_arrival) {
        next = job_id;
        next_arrival = job.arrival;
      }
    }
    return next;
  }

  // Runs a job, publishes its result unless another instance finished it meanwhile, and reports the final
  // state. False when the stop signal interrupted it (the loop then ends without a final report).
  bool run_job(const std::string& job_id) {
    membership_.set_jobs_in_progress(1);
    statuses_.report(job_id, deflash_bus_JOB_STATE_RUNNING, 0, "started");
    log_.info(job_id, "started");
    const Clock::time_point start = Clock::now();
    Outcome outcome = process(job_id);
    const double ms = ms_since(start);

    statuses_.refresh();
    const auto status = statuses_.latest(job_id);
    if (stop_ && !outcome.ok) {
      // Stopped while waiting (for a hot-folder scan, a reference model): not the job's fault. No final
      // report, so that the instance that owns it once this one has left runs it.
      log_.info(job_id, "interrupted by the stop signal; left to the other instances: " + outcome.message);
      pending_.erase(job_id);
      return false;
    }
    if (finished_elsewhere(status, membership_.worker_id())) {
      log_.warn(job_id, "finished meanwhile by " + status->worker_id + "; this result is dropped");
    } else {
      publish_and_report(job_id, outcome, ms);
    }
    finish_here(job_id);
    membership_.set_jobs_in_progress(0);
    return true;
  }

  Outcome process(const std::string& job_id) {
    try {
      return handler_.process(job_id, [&](float progress, const std::string& message) {
        statuses_.report(job_id, deflash_bus_JOB_STATE_RUNNING, progress, message);
      });
    } catch (const std::exception& e) {
      return Outcome{false, std::string("internal error: ") + e.what(), {}};
    } catch (...) {
      return Outcome{false, "internal error of unknown type", {}};
    }
  }

  void publish_and_report(const std::string& job_id, Outcome& outcome, double ms) {
    try {
      if (outcome.publish) outcome.publish();
    } catch (const std::exception& e) {
      outcome = Outcome{false, std::string("could not publish the result: ") + e.what(), {}};
    }
    try {
      statuses_.report(job_id, outcome.ok ? deflash_bus_JOB_STATE_DONE : deflash_bus_JOB_STATE_FAILED, 1,
                       outcome.message);
    } catch (const std::exception& e) {
      log_.error(job_id, std::string("could not report the job's final state: ") + e.what());
    }
    const std::string line =
        (outcome.ok ? "done in " : "failed after ") + std::to_string(int(ms)) + " ms: " + outcome.message;
    if (outcome.ok) log_.info(job_id, line);
    else log_.warn(job_id, line);
  }

  void finish_here(const std::string& job_id) {
    handler_.forget(job_id);
    statuses_.forget(job_id);
    finished_.add(job_id);
    pending_.erase(job_id);
  }

  StageHandler& handler_;
  Membership& membership_;
  StatusBoard& statuses_;
  Log& log_;
  const std::atomic<bool>& stop_;
  const StageLoopOptions& options_;
  std::map<std::string, PendingJob> pending_;
  RecentlyFinished finished_;
  std::uint64_t arrivals_ = 0;
  bool ready_ = false;
  std::vector<std::string> arrived_;
};

}  // namespace

void run_stage_loop(StageHandler& handler, Membership& membership, StatusBoard& statuses, Log& log,
                    const std::atomic<bool>& stop, const StageLoopOptions& options) {
  StageLoop(handler, membership, statuses, log, stop, options).run();
}

}  // namespace deflash::service
