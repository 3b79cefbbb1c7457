// The stage loop's decisions without a bus: who owns a job given the members, claims and leases; when a job
// is finished; which reports and inputs are ignored; who takes over after a death.
#include <gtest/gtest.h>

#include <map>
#include <set>
#include <string>
#include <vector>

#include "deflash/service/membership.hpp"
#include "deflash/service/ownership.hpp"
#include "deflash/service/status_board.hpp"

namespace deflash::service {
namespace {

const std::vector<std::string> kMembers{"seg-a", "seg-b", "seg-c"};

StatusEntry report(deflash_bus_JobState state, const std::string& worker) { return {state, 0.5f, "", worker}; }

// A liveness oracle: the workers whose lease has not run out.
auto live(std::set<std::string> workers) {
  return [workers = std::move(workers)](const std::string& worker) { return workers.count(worker) != 0; };
}

// Who owns the job, asked of every member: exactly the members that answer ThisInstance.
std::vector<std::string> owners(const std::string& job_id, const std::optional<StatusEntry>& latest,
                                const std::vector<std::string>& members, const std::set<std::string>& alive) {
  std::vector<std::string> found;
  for (const std::string& self : members)
    if (owner_of(job_id, latest, self, members, live(alive)) == JobOwner::ThisInstance) found.push_back(self);
  return found;
}

TEST(Rendezvous, NoWorkersNoOwner) { EXPECT_EQ(rendezvous_owner("job", {}), ""); }

// Pinned: every instance of every version must rank workers the same way, or two would own a job.
TEST(Rendezvous, ScoresAreStable) {
  EXPECT_EQ(rendezvous_score("job-1", "seg-a"), 0xcdc2c77a30847d2eull);
  EXPECT_EQ(rendezvous_score("20261219-0001", "registration-host-1234"), 0xb906caf373c22e6dull);
}

TEST(Rendezvous, TheOwnerDoesNotDependOnTheMembersOrder) {
  for (int i = 0; i < 50; ++i) {
    const std::string job = "job-" + std::to_string(i);
    EXPECT_EQ(rendezvous_owner(job, {"a", "b", "c"}), rendezvous_owner(job, {"c", "a", "b"}));
  }
}

TEST(Rendezvous, RemovingAWorkerMovesOnlyItsJobs) {
  int moved = 0, owned_by_b = 0;
  for (int i = 0; i < 300; ++i) {
    const std::string job = "job-" + std::to_string(i);
    const std::string before = rendezvous_owner(job, {"a", "b", "c"});
    const std::string after = rendezvous_owner(job, {"a", "c"});
    if (before == "b") ++owned_by_b;
    else EXPECT_EQ(after, before) << job;
    if (after != before) ++moved;
  }
  EXPECT_EQ(moved, owned_by_b);
  EXPECT_GT(owned_by_b, 60);  // about a third each
  EXPECT_LT(owned_by_b, 140);
}

TEST(Ownership, AnUnclaimedJobHasExactlyOneOwnerItsRendezvousOwner) {
  for (int i = 0; i < 30; ++i) {
    const std::string job = "job-" + std::to_string(i);
    const auto found = owners(job, std::nullopt, kMembers, {kMembers.begin(), kMembers.end()});
    ASSERT_EQ(found.size(), 1u) << job;
    EXPECT_EQ(found.front(), rendezvous_owner(job, kMembers));
    // A QUEUED report (by whoever) does not claim it.
    EXPECT_EQ(owners(job, report(deflash_bus_JOB_STATE_QUEUED, "seg-x"), kMembers, {kMembers.begin(), kMembers.end()}),
              found);
  }
}

TEST(Ownership, ALiveClaimKeepsTheJobWithItsClaimantWhoeverTheRendezvousOwnerIs) {
  const std::string job = "job-7";
  const std::string hashed = rendezvous_owner(job, kMembers);
  const std::string claimant = hashed == "seg-a" ? "seg-b" : "seg-a";
  const auto running = report(deflash_bus_JOB_STATE_RUNNING, claimant);
  const std::set<std::string> alive{kMembers.begin(), kMembers.end()};
  EXPECT_EQ(owner_of(job, running, hashed, kMembers, live(alive)), JobOwner::AnotherInstance);
  EXPECT_EQ(owners(job, running, kMembers, alive), std::vector<std::string>{});  // the claimant is running it
  // The claimant itself sees the job as the rendezvous owner's: harmless, since an instance runs a job to
  // its end (and forgets it) before it decides again.
  EXPECT_EQ(owner_of(job, running, claimant, kMembers, live(alive)), JobOwner::AnotherInstance);
}

TEST(Ownership, AfterTheClaimantDiesTheRendezvousOwnerAmongTheOthersTakesOver) {
  const std::string job = "job-3";
  const std::string dead = rendezvous_owner(job, kMembers);
  std::vector<std::string> survivors;
  for (const auto& m : kMembers)
    if (m != dead) survivors.push_back(m);
  const auto running = report(deflash_bus_JOB_STATE_RUNNING, dead);
  // While the dead instance's lease runs, its claim holds (it may only be slow).
  EXPECT_EQ(owners(job, running, survivors, {kMembers.begin(), kMembers.end()}), std::vector<std::string>{});
  // Once the lease has run out it is no member and no longer live: exactly one survivor takes the job.
  const auto taken = owners(job, running, survivors, {survivors.begin(), survivors.end()});
  ASSERT_EQ(taken.size(), 1u);
  EXPECT_EQ(taken.front(), rendezvous_owner(job, survivors));
}

TEST(Ownership, AFinishedJobIsFinishedForEveryone) {
  const std::set<std::string> alive{kMembers.begin(), kMembers.end()};
  for (const auto state : {deflash_bus_JOB_STATE_DONE, deflash_bus_JOB_STATE_FAILED})
    for (const std::string& self : kMembers)
      EXPECT_EQ(owner_of("job-1", report(state, "seg-b"), self, kMembers, live(alive)), JobOwner::Finished);
}

TEST(Ownership, NoReadyMembersNoOwner) {
  EXPECT_EQ(owner_of("job-1", std::nullopt, "seg-a", {}, live({})), JobOwner::AnotherInstance);
}

TEST(Ownership, AResultIsDroppedOnlyWhenAnotherInstanceFinishedTheJob) {
  EXPECT_FALSE(finished_elsewhere(std::nullopt, "seg-a"));
  EXPECT_FALSE(finished_elsewhere(report(deflash_bus_JOB_STATE_RUNNING, "seg-b"), "seg-a"));
  EXPECT_FALSE(finished_elsewhere(report(deflash_bus_JOB_STATE_DONE, "seg-a"), "seg-a"));
  EXPECT_TRUE(finished_elsewhere(report(deflash_bus_JOB_STATE_DONE, "seg-b"), "seg-a"));
  EXPECT_TRUE(finished_elsewhere(report(deflash_bus_JOB_STATE_FAILED, "seg-b"), "seg-a"));
}

TEST(JobStatuses, ALateNonFinalReportDoesNotReopenAFinishedJob) {
  JobStatuses statuses(deflash_bus_STAGE_SEGMENTATION);
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "job-1", report(deflash_bus_JOB_STATE_RUNNING, "seg-a"));
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "job-1", report(deflash_bus_JOB_STATE_DONE, "seg-a"));
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "job-1", report(deflash_bus_JOB_STATE_RUNNING, "seg-b"));
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "job-1", report(deflash_bus_JOB_STATE_QUEUED, "seg-c"));
  ASSERT_TRUE(statuses.latest("job-1"));
  EXPECT_EQ(statuses.latest("job-1")->state, deflash_bus_JOB_STATE_DONE);
  EXPECT_EQ(statuses.latest("job-1")->worker_id, "seg-a");
}

TEST(JobStatuses, AQueuedReportArrivingAfterAClaimDoesNotUndoIt) {
  JobStatuses statuses(deflash_bus_STAGE_ACQUISITION);
  statuses.apply(deflash_bus_STAGE_ACQUISITION, "job-1", report(deflash_bus_JOB_STATE_RUNNING, "acq-a"));
  // The job store's acknowledgement, from its history, after the claim.
  statuses.apply(deflash_bus_STAGE_ACQUISITION, "job-1", report(deflash_bus_JOB_STATE_QUEUED, "job-store@h:1"));
  EXPECT_EQ(statuses.latest("job-1")->state, deflash_bus_JOB_STATE_RUNNING);
  EXPECT_EQ(statuses.latest("job-1")->worker_id, "acq-a");
}

TEST(JobStatuses, ProgressReplacesProgressAndAFinalReportReplacesAnother) {
  JobStatuses statuses(deflash_bus_STAGE_SEGMENTATION);
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "job-1", report(deflash_bus_JOB_STATE_QUEUED, "seg-a"));
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "job-1", report(deflash_bus_JOB_STATE_RUNNING, "seg-b"));
  EXPECT_EQ(statuses.latest("job-1")->worker_id, "seg-b");
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "job-1", report(deflash_bus_JOB_STATE_FAILED, "seg-b"));
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "job-1", report(deflash_bus_JOB_STATE_DONE, "seg-c"));
  EXPECT_EQ(statuses.latest("job-1")->state, deflash_bus_JOB_STATE_DONE);
}

TEST(JobStatuses, ALaterStagesReportMeansThisStageIsDoneAndAnEarlierStagesIsIgnored) {
  JobStatuses statuses(deflash_bus_STAGE_SEGMENTATION);
  statuses.apply(deflash_bus_STAGE_REGISTRATION, "job-1", report(deflash_bus_JOB_STATE_DONE, "reg-a"));
  EXPECT_FALSE(statuses.latest("job-1"));
  statuses.apply(deflash_bus_STAGE_PATHFIT, "job-1", report(deflash_bus_JOB_STATE_RUNNING, "fit-a"));
  ASSERT_TRUE(statuses.latest("job-1"));
  EXPECT_EQ(statuses.latest("job-1")->state, deflash_bus_JOB_STATE_DONE);
  // A known final report of this stage stays as it was (with the instance that finished it).
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "job-2", report(deflash_bus_JOB_STATE_FAILED, "seg-a"));
  statuses.apply(deflash_bus_STAGE_PATHFIT, "job-2", report(deflash_bus_JOB_STATE_RUNNING, "fit-a"));
  EXPECT_EQ(statuses.latest("job-2")->state, deflash_bus_JOB_STATE_FAILED);
  EXPECT_EQ(statuses.latest("job-2")->worker_id, "seg-a");
}

TEST(JobStatuses, BeyondItsBoundFinishedJobsAreForgottenRunningOnesKept) {
  JobStatuses statuses(deflash_bus_STAGE_SEGMENTATION, 10);
  statuses.apply(deflash_bus_STAGE_SEGMENTATION, "running", report(deflash_bus_JOB_STATE_RUNNING, "seg-a"));
  for (int i = 0; i < 30; ++i)
    statuses.apply(deflash_bus_STAGE_SEGMENTATION, "done-" + std::to_string(i), report(deflash_bus_JOB_STATE_DONE, "seg-a"));
  EXPECT_LE(statuses.size(), 10u);
  ASSERT_TRUE(statuses.latest("running"));
  EXPECT_EQ(statuses.latest("running")->state, deflash_bus_JOB_STATE_RUNNING);
}

TEST(RecentlyFinished, ADuplicateInputOfAFinishedJobIsRecognizedUntilItFallsOut) {
  RecentlyFinished finished(3);
  finished.add("a");
  finished.add("b");
  finished.add("a");  // again: still one entry
  finished.add("c");
  EXPECT_TRUE(finished.contains("a"));
  finished.add("d");
  EXPECT_FALSE(finished.contains("a"));
  EXPECT_TRUE(finished.contains("b"));
  EXPECT_TRUE(finished.contains("d"));
  EXPECT_FALSE(finished.contains("e"));
}

}  // namespace
}  // namespace deflash::service
