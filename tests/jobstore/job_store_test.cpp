// The job store on its own: what it keeps, that a commit survives the writer being killed mid-write (WAL),
// that a damaged file is refused naming the file, the retention, and where an unfinished job resumes.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>

#include "deflash/jobstore/job_store.hpp"
#include "deflash/jobstore/resume.hpp"
#include "error_of.hpp"
#include "scratch_dir.hpp"

namespace deflash::jobstore {
namespace {

namespace fs = std::filesystem;
using testing::ScratchDir;

Bytes bytes_of(const std::string& text) { return Bytes(text.begin(), text.end()); }

StoredStatus status(int stage, int state, const std::string& worker = "w", long long at = 1) {
  return StoredStatus{stage, state, worker, at, bytes_of("cdr-" + std::to_string(stage) + "-" + std::to_string(state))};
}

TEST(JobStore, KeepsRequestsSamplesAndReportsAcrossReopening) {
  ScratchDir dir;
  const fs::path file = dir.path() / "jobs.sqlite";
  {
    JobStore store(file);
    EXPECT_TRUE(store.add_request("J-1", bytes_of("request-1"), 100));
    EXPECT_FALSE(store.add_request("J-1", bytes_of("other"), 200)) << "a request is accepted once";
    EXPECT_TRUE(store.add_request("J-2", bytes_of("request-2"), 300));
    EXPECT_FALSE(store.put_sample("J-unknown", "deflash_scan", bytes_of("x"))) << "only accepted jobs' samples are kept";
    EXPECT_TRUE(store.put_sample("J-1", "deflash_scan", bytes_of("scan-old")));
    EXPECT_TRUE(store.put_sample("J-1", "deflash_scan", bytes_of("scan")));
    store.set_model("J-1", "P-81@0123");
    store.put_model("P-81@0123", bytes_of("model"));
    EXPECT_TRUE(store.put_status("J-1", status(0, 2), 400));
    EXPECT_TRUE(store.put_status("J-1", status(1, 1), 410));
    EXPECT_TRUE(store.put_status("J-2", status(2, 3), 500));  // failed: finished
    EXPECT_FALSE(store.put_status("J-2", status(2, 1), 510)) << "a late progress report must not reopen a failed stage";
  }
  JobStore store(file);
  const std::vector<StoredJob> jobs = store.jobs();
  ASSERT_EQ(jobs.size(), 2u);
  EXPECT_EQ(jobs[0].job_id, "J-1");
  EXPECT_EQ(jobs[0].request, bytes_of("request-1"));
  EXPECT_EQ(jobs[0].accepted_at_ns, 100);
  EXPECT_FALSE(jobs[0].finished);
  EXPECT_EQ(jobs[0].model_id, "P-81@0123");
  EXPECT_TRUE(jobs[1].finished);
  EXPECT_EQ(jobs[1].finished_at_ns, 500);
  EXPECT_EQ(store.sample("J-1", "deflash_scan"), bytes_of("scan"));
  EXPECT_EQ(store.model("P-81@0123"), bytes_of("model"));
  ASSERT_EQ(store.statuses("J-1").size(), 2u);
  EXPECT_EQ(store.statuses("J-1")[1].state, 1);
  ASSERT_EQ(store.statuses("J-2").size(), 1u);
  EXPECT_EQ(store.statuses("J-2")[0].state, 3);
}

// A child commits requests as fast as it can and tells the parent each one it committed; the parent kills
// it (SIGKILL) in the middle of further writes. Every request the child reported is in the store afterwards,
// whole, and the file opens and passes the integrity check.
TEST(JobStore, ACommittedRequestSurvivesTheWriterBeingKilledMidWrite) {
  ScratchDir dir;
  const fs::path file = dir.path() / "jobs.sqlite";
  { JobStore create(file); }
  int pipe_fds[2];
  ASSERT_EQ(::pipe(pipe_fds), 0);
  const Bytes payload(256 * 1024, 0x5a);  // a quarter megabyte per request: the kill lands inside a write
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(pipe_fds[0]);
    try {
      JobStore store(file);
      for (int i = 0;; ++i) {
        Bytes request = payload;
        request[0] = static_cast<std::uint8_t>(i);
        store.add_request("J-" + std::to_string(i), request, i);
        if (::write(pipe_fds[1], &i, sizeof i) != sizeof i) ::_exit(3);
      }
    } catch (...) {
      ::_exit(2);
    }
  }
  ::close(pipe_fds[1]);
  int committed = -1, value = 0;
  while (committed < 20 && ::read(pipe_fds[0], &value, sizeof value) == sizeof value) committed = value;
  ::kill(child, SIGKILL);
  // Whatever else it reported before dying was committed as well.
  while (::read(pipe_fds[0], &value, sizeof value) == sizeof value) committed = value;
  ::close(pipe_fds[0]);
  int wait_status = 0;
  ASSERT_EQ(::waitpid(child, &wait_status, 0), child);
  ASSERT_TRUE(WIFSIGNALED(wait_status)) << "the writer ended by itself (status " << wait_status << ")";
  ASSERT_GE(committed, 20);
  EXPECT_TRUE(fs::exists(file.string() + "-wal")) << "the store writes through a write-ahead log";

  JobStore store(file);  // opens: integrity check passed
  const std::vector<StoredJob> jobs = store.jobs();
  ASSERT_GE(jobs.size(), std::size_t(committed + 1));
  for (int i = 0; i <= committed; ++i) {
    const auto job = store.job("J-" + std::to_string(i));
    ASSERT_TRUE(job) << "J-" << i << " was committed and acknowledged, then lost";
    ASSERT_EQ(job->request.size(), payload.size()) << "J-" << i;
    EXPECT_EQ(job->request[0], static_cast<std::uint8_t>(i));
    EXPECT_EQ(job->request.back(), 0x5a);
  }
  EXPECT_TRUE(store.add_request("J-after", bytes_of("r"), 1)) << "the store takes requests again";
}

TEST(JobStore, AFileThatIsNotAJobStoreIsRefusedNamingIt) {
  ScratchDir dir;
  const fs::path garbage = dir.path() / "garbage.sqlite";
  std::ofstream(garbage) << std::string(8192, 'x');
  const std::string message = testing::error_of([&] { JobStore store(garbage); });
  EXPECT_NE(message.find(garbage.string()), std::string::npos) << message;
  EXPECT_NE(message.find("not a database"), std::string::npos) << message;

  // A store whose pages were overwritten in the middle.
  const fs::path damaged = dir.path() / "damaged.sqlite";
  {
    JobStore store(damaged);
    for (int i = 0; i < 12; ++i) store.add_request("J-" + std::to_string(i), Bytes(20000, std::uint8_t(i)), i);
  }
  {
    // Fold the WAL into the file first, so that the damage is in the pages SQLite reads.
    JobStore checkpoint(damaged);
  }
  fs::remove(damaged.string() + "-wal");
  fs::remove(damaged.string() + "-shm");
  {
    std::fstream f(damaged, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(4096 + 100);
    const std::string noise(3 * 4096, '\x7f');
    f.write(noise.data(), std::streamsize(noise.size()));
  }
  const std::string damage = testing::error_of([&] { JobStore store(damaged); });
  EXPECT_NE(damage.find(damaged.string()), std::string::npos) << damage;
  EXPECT_TRUE(damage.find("corrupt") != std::string::npos || damage.find("malformed") != std::string::npos) << damage;
}

TEST(JobStore, FinishedJobsBeyondTheRetentionGoUnfinishedOnesStay) {
  ScratchDir dir;
  JobStore store(dir.path() / "jobs.sqlite");
  const long long hour = 3600LL * 1000000000LL;
  for (int i = 0; i < 6; ++i) {
    const std::string id = "J-" + std::to_string(i);
    store.add_request(id, bytes_of("r"), i * hour);
    if (i != 0) store.put_status(id, status(kRobotGatewayStage, kStateDone), i * hour);  // J-0 never finishes
  }
  Retention retention;
  retention.jobs = 3;
  retention.age = std::chrono::hours(100);
  EXPECT_EQ(store.prune(retention, 6 * hour), (std::vector<std::string>{"J-2", "J-1"}));
  retention.age = std::chrono::hours(2);  // finished at 3, 4, 5 h; now 6 h: only J-4 and J-5 are young enough
  EXPECT_EQ(store.prune(retention, 6 * hour), (std::vector<std::string>{"J-3"}));
  std::vector<std::string> kept;
  for (const StoredJob& job : store.jobs()) kept.push_back(job.job_id);
  EXPECT_EQ(kept, (std::vector<std::string>{"J-0", "J-4", "J-5"}));
}

TEST(ResumePlan, ContinuesAfterTheLastFinishedStage) {
  // Nothing reported: the request goes back on the bus.
  ResumePlan plan = resume_plan({});
  EXPECT_FALSE(plan.finished);
  EXPECT_TRUE(plan.request);
  // Acquisition running when the cell died: the request again.
  EXPECT_TRUE(resume_plan({status(0, 1)}).request);
  // Registration done, segmentation running: segmentation gets the aligned scan again.
  plan = resume_plan({status(0, 2), status(1, 2), status(2, 1)});
  EXPECT_FALSE(plan.request);
  EXPECT_EQ(plan.next_stage, 2);
  EXPECT_EQ(plan.input_topic, "deflash_aligned_scan");
  EXPECT_EQ(plan.final_stages, (std::vector<int>{0, 1}));
  // A later stage's report shows the earlier one finished even without its DONE.
  plan = resume_plan({status(3, 1)});
  EXPECT_EQ(plan.next_stage, 3);
  EXPECT_EQ(plan.input_topic, "deflash_flash_report");
  // The gateway published its program but did not report DONE: it runs again from the path.
  plan = resume_plan({status(3, 2), status(4, 1)});
  EXPECT_EQ(plan.next_stage, 4);
  EXPECT_EQ(plan.input_topic, "deflash_grinding_path");
  EXPECT_TRUE(resume_plan({status(4, 2)}).finished);
  EXPECT_TRUE(resume_plan({status(0, 2), status(1, 3)}).finished);
}

}  // namespace
}  // namespace deflash::jobstore
