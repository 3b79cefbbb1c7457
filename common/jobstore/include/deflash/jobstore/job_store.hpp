#pragma once
// The cell's durable memory of its jobs: one SQLite file in WAL mode, written by one process (the job-store
// service). A request is committed (synchronous=FULL) before the service acknowledges it, so a job the cell
// acknowledged survives any crash of any process; with it the store keeps each job's latest sample per
// stage-result topic and its latest status per stage, as the serialized (CDR) bytes that travelled, so that
// they can be put back on the bus unchanged.
//
// Samples are opaque here: the store knows job ids, topic names, stage numbers and states (the bus enums'
// values, deflash_bus_Stage and deflash_bus_JobState), never a bus type.
#include <chrono>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace deflash::jobstore {

using Bytes = std::vector<std::uint8_t>;

// Bus enum values the store needs to tell a finished job (job.idl).
inline constexpr int kStageCount = 5;          // acquisition .. robot gateway
inline constexpr int kRobotGatewayStage = 4;   // STAGE_ROBOT_GATEWAY
inline constexpr int kStateDone = 2;           // JOB_STATE_DONE
inline constexpr int kStateFailed = 3;         // JOB_STATE_FAILED
inline bool is_final_state(int state) { return state == kStateDone || state == kStateFailed; }

struct StoredStatus {
  int stage = 0;
  int state = 0;
  std::string worker_id;
  long long updated_at_ns = 0;
  Bytes cdr;
};

struct StoredSample {
  std::string topic;
  Bytes cdr;
};

struct StoredJob {
  std::string job_id;
  Bytes request;                 // the JobRequest as the MES sent it
  long long accepted_at_ns = 0;  // when the store committed it (the acknowledgement)
  bool finished = false;         // done at the robot gateway, or failed at some stage
  long long finished_at_ns = 0;
  std::string model_id;          // of its reference model, once acquisition has published it
};

// How long finished jobs stay readable: at most `jobs` of them, none older than `age` (since they finished).
// Unfinished jobs are never removed.
struct Retention {
  std::size_t jobs = 64;
  std::chrono::seconds age = std::chrono::hours(24 * 7);
};

class JobStore {
 public:
  // Opens (or creates) the store. Throws Error naming the file when it cannot be opened, is not a SQLite
  // database, fails its integrity check, or is a database of something else.
  explicit JobStore(const std::filesystem::path& file);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  const std::filesystem::path& file() const noexcept { return file_; }

  // Commits a new request; false (nothing changed) when the job is already known: a request is accepted once.
  bool add_request(const std::string& job_id, const Bytes& request, long long now_ns);
  bool has_job(const std::string& job_id) const;
  std::optional<StoredJob> job(const std::string& job_id) const;
  // Every job kept, in the order they were accepted.
  std::vector<StoredJob> jobs() const;

  // The latest sample of a job on a topic (replacing the one kept). Unknown jobs are ignored (false): the
  // store keeps only what belongs to jobs it accepted.
  bool put_sample(const std::string& job_id, const std::string& topic, const Bytes& cdr);
  std::optional<Bytes> sample(const std::string& job_id, const std::string& topic) const;
  std::vector<StoredSample> samples(const std::string& job_id) const;
  void remove_sample(const std::string& job_id, const std::string& topic);

  // A stage's report on a job. A final report is never replaced by a later non-final one (a slow instance's
  // late progress must not reopen it). False when ignored. When the report finishes the job, it is marked
  // finished.
  bool put_status(const std::string& job_id, const StoredStatus& status, long long now_ns);
  std::vector<StoredStatus> statuses(const std::string& job_id) const;

  void set_model(const std::string& job_id, const std::string& model_id);
  void put_model(const std::string& model_id, const Bytes& cdr);
  std::optional<Bytes> model(const std::string& model_id) const;

  // Removes the finished jobs beyond the retention (oldest first) and the models no kept job uses; returns
  // the removed jobs' ids.
  std::vector<std::string> prune(const Retention& retention, long long now_ns);

  struct Db;  // the SQLite connection (job_store.cpp)

 private:
  std::filesystem::path file_;
  std::unique_ptr<Db> db_;
};

}  // namespace deflash::jobstore
