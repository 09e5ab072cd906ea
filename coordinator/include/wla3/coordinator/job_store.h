// The coordinator's job store: jobs, stages, attempts (with one row per rank),
// artifacts and events in SQLite (WAL, synchronous=NORMAL), so that the coordinator
// can be killed at any moment (kill -9) and restarted on the same file without losing
// anything it acknowledged. A submit is acknowledged only after its transaction commits.
//
// Thread-safety: one JobStore may be used from several threads; calls are serialised
// by an internal mutex. Transaction() runs `fn` atomically (all or nothing).
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/jobs/job_spec.h"

struct sqlite3;

namespace wla3::coordinator {

// Job states. A job is active while queued or running.
inline constexpr const char* kJobQueued = "queued";
inline constexpr const char* kJobRunning = "running";
inline constexpr const char* kJobSucceeded = "succeeded";
inline constexpr const char* kJobFailed = "failed";
inline constexpr const char* kJobCancelled = "cancelled";
// Stage states: pending, running, succeeded, failed, cancelled.
inline constexpr const char* kStagePending = "pending";
// Attempt states: running, succeeded, failed, lost (a worker died or vanished),
// cancelled, handed_back (a draining worker gave it back).
inline constexpr const char* kAttemptRunning = "running";
inline constexpr const char* kAttemptLost = "lost";

bool IsTerminalJobState(const std::string& state);

struct JobRecord {
  int64_t seq = 0;  // submission order
  std::string id;
  std::string name;
  std::string spec_name;
  std::string spec_yaml;
  std::string client_request;  // "client_id/request_id" of the submit
  std::string state = kJobQueued;
  std::string message;
  std::string result_json;
  int64_t created_ms = 0;
  int64_t updated_ms = 0;
  int64_t ended_ms = 0;
};

struct StageRecord {
  std::string job_id;
  int index = 0;
  std::string name;
  std::string kind;
  std::string state = kStagePending;
  int world_min = 1;
  int world_max = 1;
  int max_attempts = 1;
  int attempts_used = 0;     // attempts that count against max_attempts
  int attempts_started = 0;  // every attempt, for ids and generations
  std::string options_json;
  int64_t checkpoint_interval = 0;
  int64_t step = 0;
  int64_t total = 0;
  std::string unit;
  std::string metrics_json = "{}";
  std::string result_json;
  std::string message;
  std::string checkpoint_path;  // latest checkpoint reported by rank 0
  int64_t checkpoint_step = 0;
  int64_t started_ms = 0;
  int64_t ended_ms = 0;
};

struct RankRecord {
  std::string attempt_id;
  int rank = 0;
  std::string worker_id;
  std::string state = "running";
  int64_t step = 0;
  int64_t total = 0;
  std::string metrics_json = "{}";
  std::string result_json;
  std::string message;
};

struct AttemptRecord {
  std::string id;
  std::string job_id;
  int stage_index = 0;
  int number = 0;  // 1-based within its stage
  uint32_t generation = 0;
  std::string state = kAttemptRunning;
  std::string message;
  int64_t started_ms = 0;
  int64_t ended_ms = 0;
  std::vector<RankRecord> ranks;  // by rank
};

struct ArtifactRecord {
  std::string job_id;
  int stage_index = 0;
  std::string attempt_id;
  std::string kind;  // "checkpoint", "result", ...
  std::string path;
  std::string sha256;
  int64_t size = 0;
  std::string producer;  // worker id
  int64_t created_ms = 0;
};

struct EventRecord {
  int64_t seq = 0;
  std::string job_id;
  int64_t time_ms = 0;
  std::string kind;
  std::string message;
};

// One row of a stage's metric history: rank 0's metrics as reported at `step`.
struct MetricRow {
  int stage_index = 0;
  int64_t step = 0;
  int64_t time_ms = 0;  // coordinator wall clock when the report arrived
  std::string metrics_json = "{}";
};

class JobStore {
 public:
  // Opens or creates the database at `path` (":memory:" for tests). Errors: IoError
  // (cannot open), Corruption (not a wla3 store, or a newer schema).
  static Expected<std::unique_ptr<JobStore>> Open(const std::string& path);
  ~JobStore();
  JobStore(const JobStore&) = delete;
  JobStore& operator=(const JobStore&) = delete;

  // Runs `fn` inside one transaction; commits when it returns OK, rolls back otherwise.
  // Calls made by `fn` on this store join the transaction. Not reentrant across threads.
  Status Transaction(const std::function<Status()>& fn);

  // Inserts a job with one stage row per pipeline entry and a "submitted" event, and
  // returns it with its new id ("job-<seq>"). If `client_request` is not empty and a
  // job with it exists, returns that job instead (a retried submit is not duplicated).
  Expected<JobRecord> CreateJob(const jobs::JobSpec& spec, const std::string& spec_name,
                                const std::string& spec_yaml, const std::string& client_request,
                                int64_t now_ms);
  Expected<JobRecord> GetJob(const std::string& id);  // NotFound if absent
  // Most recent first; `limit` 0 means all. `active_only`: queued or running.
  Expected<std::vector<JobRecord>> ListJobs(int limit, bool active_only);
  // How many jobs are in each state; only states that some job is in.
  Expected<std::map<std::string, int64_t>> CountJobsByState();
  Status UpdateJob(const JobRecord& job);

  Expected<std::vector<StageRecord>> GetStages(const std::string& job_id);
  Status UpdateStage(const StageRecord& stage);

  Status InsertAttempt(const AttemptRecord& attempt);
  Status UpdateAttempt(const AttemptRecord& attempt);  // the row and its ranks
  Expected<std::vector<AttemptRecord>> AttemptsOf(const std::string& job_id);
  Expected<std::vector<AttemptRecord>> RunningAttempts();

  Status AddArtifact(const ArtifactRecord& artifact);  // same (job, path): replaced
  Expected<std::vector<ArtifactRecord>> ArtifactsOf(const std::string& job_id);

  // Appends an event. A job keeps at most max_events_per_job() of them: past it, the
  // oldest are deleted but the first (its submission), so that a job retried without end
  // cannot grow the store.
  Status AddEvent(const std::string& job_id, const std::string& kind, const std::string& message,
                  int64_t now_ms);
  // REQUIRES: >= 2. Default: 10000.
  void set_max_events_per_job(int n);
  int max_events_per_job() const { return max_events_per_job_; }
  // Events with seq > after_seq in order; `limit` 0 means all.
  Expected<std::vector<EventRecord>> EventsOf(const std::string& job_id, int64_t after_seq,
                                              int limit);

  // Appends to a stage's metric history, bounded: a row at a step the history already
  // holds replaces it (a resumed attempt repeats steps); once the stage holds max_rows / 2
  // rows, a row closer to the last one than their mean spacing is dropped (returns false)
  // unless `keep` (a final report); past max_rows every second row is deleted, the first
  // and last kept. So a stage never holds more than max_rows rows, spread over its whole
  // run. REQUIRES: max_rows >= 4.
  Expected<bool> AddMetricRow(const std::string& job_id, const MetricRow& row, int max_rows,
                              bool keep);
  // A stage's history by step (stage_index -1: every stage's, by stage then step).
  Expected<std::vector<MetricRow>> MetricsOf(const std::string& job_id, int stage_index);

 private:
  explicit JobStore(sqlite3* db) : db_(db) {}
  Status Exec(const char* sql);
  Status ExecLocked(const char* sql);

  std::recursive_mutex mu_;
  sqlite3* db_;
  int txn_depth_ = 0;
  int max_events_per_job_ = 10000;
};

}  // namespace wla3::coordinator
