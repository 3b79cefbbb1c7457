#include "deflash/jobstore/job_store.hpp"

#include <sqlite3.h>

#include "deflash/core/error.hpp"

namespace deflash::jobstore {
namespace {

// "dfjs" in the database header: a SQLite file of something else is refused, not adopted.
constexpr int kApplicationId = 0x64666a73;
constexpr int kSchemaVersion = 1;

constexpr const char* kSchema = R"sql(
CREATE TABLE IF NOT EXISTS jobs (
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  job_id TEXT NOT NULL UNIQUE,
  request BLOB NOT NULL,
  accepted_at_ns INTEGER NOT NULL,
  finished INTEGER NOT NULL DEFAULT 0,
  finished_at_ns INTEGER NOT NULL DEFAULT 0,
  model_id TEXT NOT NULL DEFAULT '');
CREATE TABLE IF NOT EXISTS samples (
  job_id TEXT NOT NULL REFERENCES jobs(job_id) ON DELETE CASCADE,
  topic TEXT NOT NULL,
  cdr BLOB NOT NULL,
  PRIMARY KEY (job_id, topic));
CREATE TABLE IF NOT EXISTS statuses (
  job_id TEXT NOT NULL REFERENCES jobs(job_id) ON DELETE CASCADE,
  stage INTEGER NOT NULL,
  state INTEGER NOT NULL,
  worker_id TEXT NOT NULL,
  updated_at_ns INTEGER NOT NULL,
  cdr BLOB NOT NULL,
  PRIMARY KEY (job_id, stage));
CREATE TABLE IF NOT EXISTS models (
  model_id TEXT PRIMARY KEY,
  cdr BLOB NOT NULL);
)sql";

}  // namespace

struct JobStore::Db {
  sqlite3* handle = nullptr;
  std::string file;
  ~Db() { sqlite3_close_v2(handle); }

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(file + ": job store: " + what + ": " + sqlite3_errmsg(handle));
  }
  void exec(const char* sql) const {
    char* message = nullptr;
    if (sqlite3_exec(handle, sql, nullptr, nullptr, &message) != SQLITE_OK) {
      const std::string text = message ? message : sqlite3_errmsg(handle);
      sqlite3_free(message);
      throw Error(file + ": job store: " + text);
    }
  }
};

namespace {

// One prepared statement, finalized on scope exit.
class Statement {
 public:
  Statement(const JobStore::Db& db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db.handle, sql, -1, &stmt_, nullptr) != SQLITE_OK) db.fail("cannot prepare a query");
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;

  Statement& bind(int i, const std::string& text) {
    sqlite3_bind_text(stmt_, i, text.data(), int(text.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& bind(int i, const Bytes& blob) {
    sqlite3_bind_blob(stmt_, i, blob.empty() ? "" : static_cast<const void*>(blob.data()), int(blob.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& bind(int i, long long value) {
    sqlite3_bind_int64(stmt_, i, value);
    return *this;
  }
  // True while there is a row.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) db_.fail("a query failed");
    return false;
  }
  void run() { (void)step(); }
  long long integer(int column) const { return sqlite3_column_int64(stmt_, column); }
  std::string text(int column) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, column));
    return p ? std::string(p, std::size_t(sqlite3_column_bytes(stmt_, column))) : std::string();
  }
  Bytes blob(int column) const {
    const auto* p = static_cast<const std::uint8_t*>(sqlite3_column_blob(stmt_, column));
    return p ? Bytes(p, p + sqlite3_column_bytes(stmt_, column)) : Bytes();
  }

 private:
  const JobStore::Db& db_;
  sqlite3_stmt* stmt_ = nullptr;
};

// BEGIN IMMEDIATE ... COMMIT, rolled back when not committed.
class Transaction {
 public:
  explicit Transaction(const JobStore::Db& db) : db_(db) { db_.exec("BEGIN IMMEDIATE"); }
  ~Transaction() {
    if (!done_) sqlite3_exec(db_.handle, "ROLLBACK", nullptr, nullptr, nullptr);
  }
  void commit() {
    db_.exec("COMMIT");
    done_ = true;
  }

 private:
  const JobStore::Db& db_;
  bool done_ = false;
};

StoredJob job_of(const Statement& s) {
  StoredJob job;
  job.job_id = s.text(0);
  job.request = s.blob(1);
  job.accepted_at_ns = s.integer(2);
  job.finished = s.integer(3) != 0;
  job.finished_at_ns = s.integer(4);
  job.model_id = s.text(5);
  return job;
}

constexpr const char* kJobColumns = "job_id, request, accepted_at_ns, finished, finished_at_ns, model_id";

}  // namespace

JobStore::JobStore(const std::filesystem::path& file) : file_(file), db_(std::make_unique<Db>()) {
  db_->file = file.string();
  if (sqlite3_open_v2(db_->file.c_str(), &db_->handle, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX,
                      nullptr) != SQLITE_OK)
    db_->fail("cannot open");
  sqlite3_extended_result_codes(db_->handle, 1);
  sqlite3_busy_timeout(db_->handle, 5000);
  // The first read of the header: a file that is not a database fails here ("file is not a database").
  try {
    db_->exec("PRAGMA journal_mode=WAL");
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " (not a SQLite job store; move the file away to start an empty store)");
  }
  {
    Statement check(*db_, "PRAGMA quick_check");
    std::string verdict = check.step() ? check.text(0) : "no answer";
    if (verdict != "ok")
      throw Error(db_->file + ": job store: the database is corrupt (integrity check: " + verdict +
                  "); move the file away to start an empty store");
  }
  int application_id = 0, version = 0;
  {
    Statement s(*db_, "PRAGMA application_id");
    if (s.step()) application_id = int(s.integer(0));
    Statement v(*db_, "PRAGMA user_version");
    if (v.step()) version = int(v.integer(0));
  }
  bool empty = true;
  {
    Statement s(*db_, "SELECT count(*) FROM sqlite_master");
    if (s.step()) empty = s.integer(0) == 0;
  }
  if (!empty && application_id != kApplicationId)
    throw Error(db_->file + ": job store: a SQLite database of something else (application id " +
                std::to_string(application_id) + "), not a deflash job store");
  if (!empty && version != kSchemaVersion)
    throw Error(db_->file + ": job store: schema version " + std::to_string(version) + ", this build reads version " +
                std::to_string(kSchemaVersion));
  // FULL: a commit is on the disk before add_request returns, i.e. before the job is acknowledged.
  db_->exec("PRAGMA synchronous=FULL");
  db_->exec("PRAGMA foreign_keys=ON");
  if (empty) {
    Transaction t(*db_);
    db_->exec(kSchema);
    db_->exec(("PRAGMA application_id=" + std::to_string(kApplicationId)).c_str());
    db_->exec(("PRAGMA user_version=" + std::to_string(kSchemaVersion)).c_str());
    t.commit();
  }
}

JobStore::~JobStore() = default;

bool JobStore::add_request(const std::string& job_id, const Bytes& request, long long now_ns) {
  Statement s(*db_, "INSERT OR IGNORE INTO jobs (job_id, request, accepted_at_ns) VALUES (?, ?, ?)");
  s.bind(1, job_id).bind(2, request).bind(3, now_ns).run();
  return sqlite3_changes(db_->handle) > 0;
}

bool JobStore::has_job(const std::string& job_id) const {
  Statement s(*db_, "SELECT 1 FROM jobs WHERE job_id = ?");
  s.bind(1, job_id);
  return s.step();
}

std::optional<StoredJob> JobStore::job(const std::string& job_id) const {
  Statement s(*db_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE job_id = ?").c_str());
  s.bind(1, job_id);
  if (!s.step()) return std::nullopt;
  return job_of(s);
}

std::vector<StoredJob> JobStore::jobs() const {
  Statement s(*db_, (std::string("SELECT ") + kJobColumns + " FROM jobs ORDER BY seq").c_str());
  std::vector<StoredJob> all;
  while (s.step()) all.push_back(job_of(s));
  return all;
}

bool JobStore::put_sample(const std::string& job_id, const std::string& topic, const Bytes& cdr) {
  if (!has_job(job_id)) return false;
  Statement s(*db_, "INSERT OR REPLACE INTO samples (job_id, topic, cdr) VALUES (?, ?, ?)");
  s.bind(1, job_id).bind(2, topic).bind(3, cdr).run();
  return true;
}

std::optional<Bytes> JobStore::sample(const std::string& job_id, const std::string& topic) const {
  Statement s(*db_, "SELECT cdr FROM samples WHERE job_id = ? AND topic = ?");
  s.bind(1, job_id).bind(2, topic);
  if (!s.step()) return std::nullopt;
  return s.blob(0);
}

std::vector<StoredSample> JobStore::samples(const std::string& job_id) const {
  Statement s(*db_, "SELECT topic, cdr FROM samples WHERE job_id = ? ORDER BY topic");
  s.bind(1, job_id);
  std::vector<StoredSample> all;
  while (s.step()) all.push_back({s.text(0), s.blob(1)});
  return all;
}

void JobStore::remove_sample(const std::string& job_id, const std::string& topic) {
  Statement s(*db_, "DELETE FROM samples WHERE job_id = ? AND topic = ?");
  s.bind(1, job_id).bind(2, topic).run();
}

bool JobStore::put_status(const std::string& job_id, const StoredStatus& status, long long now_ns) {
  if (!has_job(job_id)) return false;
  Transaction t(*db_);
  {
    Statement known(*db_, "SELECT state FROM statuses WHERE job_id = ? AND stage = ?");
    known.bind(1, job_id).bind(2, static_cast<long long>(status.stage));
    if (known.step() && is_final_state(int(known.integer(0))) && !is_final_state(status.state)) return false;
  }
  Statement s(*db_, "INSERT OR REPLACE INTO statuses (job_id, stage, state, worker_id, updated_at_ns, cdr) VALUES (?, ?, ?, ?, ?, ?)");
  s.bind(1, job_id).bind(2, static_cast<long long>(status.stage)).bind(3, static_cast<long long>(status.state));
  s.bind(4, status.worker_id).bind(5, status.updated_at_ns).bind(6, status.cdr).run();
  const bool finishes = status.state == kStateFailed || (status.state == kStateDone && status.stage == kRobotGatewayStage);
  if (finishes) {
    Statement f(*db_, "UPDATE jobs SET finished = 1, finished_at_ns = ? WHERE job_id = ? AND finished = 0");
    f.bind(1, now_ns).bind(2, job_id).run();
  }
  t.commit();
  return true;
}

std::vector<StoredStatus> JobStore::statuses(const std::string& job_id) const {
  Statement s(*db_, "SELECT stage, state, worker_id, updated_at_ns, cdr FROM statuses WHERE job_id = ? ORDER BY stage");
  s.bind(1, job_id);
  std::vector<StoredStatus> all;
  while (s.step()) all.push_back({int(s.integer(0)), int(s.integer(1)), s.text(2), s.integer(3), s.blob(4)});
  return all;
}

void JobStore::set_model(const std::string& job_id, const std::string& model_id) {
  Statement s(*db_, "UPDATE jobs SET model_id = ? WHERE job_id = ?");
  s.bind(1, model_id).bind(2, job_id).run();
}

void JobStore::put_model(const std::string& model_id, const Bytes& cdr) {
  Statement s(*db_, "INSERT OR REPLACE INTO models (model_id, cdr) VALUES (?, ?)");
  s.bind(1, model_id).bind(2, cdr).run();
}

std::optional<Bytes> JobStore::model(const std::string& model_id) const {
  Statement s(*db_, "SELECT cdr FROM models WHERE model_id = ?");
  s.bind(1, model_id);
  if (!s.step()) return std::nullopt;
  return s.blob(0);
}

std::vector<std::string> JobStore::prune(const Retention& retention, long long now_ns) {
  std::vector<std::string> removed;
  const long long oldest_kept_ns = now_ns - static_cast<long long>(retention.age.count()) * 1000000000LL;
  {
    // Finished jobs, newest first: beyond the count or too old, they go.
    Statement s(*db_, "SELECT job_id, finished_at_ns FROM jobs WHERE finished = 1 ORDER BY finished_at_ns DESC, seq DESC");
    std::size_t kept = 0;
    while (s.step()) {
      if (kept < retention.jobs && s.integer(1) >= oldest_kept_ns) ++kept;
      else removed.push_back(s.text(0));
    }
  }
  if (removed.empty()) return removed;
  Transaction t(*db_);
  for (const std::string& job_id : removed) {
    Statement d(*db_, "DELETE FROM jobs WHERE job_id = ?");
    d.bind(1, job_id).run();
  }
  db_->exec("DELETE FROM models WHERE model_id NOT IN (SELECT model_id FROM jobs)");
  t.commit();
  return removed;
}

}  // namespace deflash::jobstore
