// The coordinator's logic: answers CLI requests, keeps the worker registry, schedules
// each job's stages as attempts onto free workers, follows their reports, retries
// attempts whose worker died (up to the stage's max_attempts) and publishes job state.
// Everything it acknowledges is in the JobStore first, so a restarted Scheduler on the
// same store carries on: running attempts are adopted again when their workers report,
// or rescheduled when no worker claims them within `adopt_grace_ms`.
//
//   auto store = JobStore::Open("jobs.db");
//   Scheduler sched(opts, store->get(), transport.get());
//   WLA3_RETURN_IF_ERROR(sched.Start());
//   ... sched.Stop();
//
// Thread-safety: all public methods may be called from any thread (one internal mutex).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "wla3/coordinator/job_store.h"
#include "wla3/coordinator/worker_registry.h"
#include "wla3/coordinator/rate_meter.h"
#include "wla3/jobs/path_rules.h"
#include "wla3/jobs/transport.h"

namespace wla3::coordinator {

struct SchedulerOptions {
  // Folder under which every job's artifacts live (<dir>/<job>/<stage>/...). Workers
  // must reach the same path (local disk, or a shared filesystem). REQUIRED.
  std::string artifact_dir;
  // After a restart, how long a running attempt waits for its workers to claim it
  // before it is rescheduled. Unit: ms. Default: 6000 (more than the worker lease).
  int64_t adopt_grace_ms = 6000;
  // Scheduling period. Unit: ms. Default: 100. REQUIRES: 10 <= tick_ms <= 10000.
  int64_t tick_ms = 100;
  // Least time between progress writes to the store per attempt. Unit: ms. Default: 1000.
  int64_t progress_persist_ms = 1000;
  // A worker reports idle a moment after the final report of its attempt (the two travel
  // separately), so the next stage, scheduled on that report, would start on fewer
  // workers than it may use and keep them for its whole run. It waits this long for such
  // a finishing worker instead. Unit: ms. Default: 1000. REQUIRES: 0..60000.
  int64_t finishing_grace_ms = 1000;
  // Largest accepted request field (spec text, ids). Unit: bytes. Default: 1 MiB.
  size_t max_request_bytes = 1 << 20;
  // Most unfinished jobs (queued or running) held at once: a submit beyond it is refused
  // (failed_precondition, naming the limit) and creates nothing, so a client cannot grow
  // the store and the schedule without bound. Default: 1000. REQUIRES: >= 1.
  int max_unfinished_jobs = 1000;
  // Events kept per job (JobStore::AddEvent: the first and the newest). Default: 10000.
  // REQUIRES: >= 2.
  int max_events_per_job = 10000;
  // Most rows of metric history kept per stage (JobStore::AddMetricRow thins past it).
  // Default: 2000. REQUIRES: 4..1000000.
  int metric_rows_per_stage = 2000;
  // Where a submitted spec's absolute path options may point (jobs/path_rules.h);
  // relative ones name the job's own artifacts. Default: no data root.
  jobs::PathRoots paths;

  Status Validate() const;
};

// What the coordinator's /metrics endpoint exposes (http_api.h): a consistent copy taken
// under the scheduler's lock.
struct SchedulerMetrics {
  std::map<std::string, int64_t> jobs_by_state;     // every job state, zeros included
  std::map<std::string, int64_t> workers_by_state;  // idle, busy, draining, lost
  struct Stage {
    std::string job_id, job_name, stage_name;
    int stage_index = 0;
    int world = 0;  // ranks of the running attempt
    int64_t step = 0, total = 0;
    std::string unit;
    double rate = 0;           // units per second
    std::string metrics_json;  // rank 0's latest progress metrics
  };
  std::vector<Stage> running;  // one per running attempt
  // Control requests answered, by (op, reply code); ops outside the known set as "other".
  std::map<std::pair<std::string, std::string>, uint64_t> requests;
};

class Scheduler {
 public:
  // `store` and `transport` must outlive the Scheduler.
  Scheduler(SchedulerOptions options, JobStore* store, jobs::CoordinatorTransport* transport);
  ~Scheduler();  // Stop()
  Scheduler(const Scheduler&) = delete;
  Scheduler& operator=(const Scheduler&) = delete;

  // Loads running attempts from the store, starts the transport and the scheduling
  // thread, and republishes the state of every recent job.
  Status Start();
  void Stop();

  // Handlers (public so tests can inject messages as the transport would).
  jobs::ControlReplyMsg HandleRequest(const jobs::ControlRequestMsg& request);
  void HandleWorkerStatus(const jobs::WorkerStatusMsg& status);
  void HandleWorkerLost(const std::string& worker_id);
  void HandleReport(const jobs::AttemptReportMsg& report);
  jobs::EchoReplyMsg HandleEcho(const jobs::EchoRequestMsg& request);

  // One scheduling pass (the thread calls it every tick_ms).
  void Tick();

  // The counts and live stage figures behind /metrics. Errors: the store's.
  Expected<SchedulerMetrics> MetricsSnapshot();

  // The absolute path of the file `relative` in job `job_id`'s artifact folder
  // (artifact_files.h; the HTTP API's file route). Errors: NotFound (no such job or
  // file), InvalidArgument (a path refused there).
  Expected<std::string> ArtifactFilePath(const std::string& job_id, const std::string& relative);

 private:
  struct Running {
    AttemptRecord rec;
    std::set<int> unclaimed;  // ranks not heard of since a restart
    // Worker -> its WorkerStatus::started_ms when it took its rank (at placement, or at
    // its claim after a coordinator restart): a status with another value comes from a
    // restarted process.
    std::map<std::string, int64_t> incarnation;
    // In-memory timers are on the monotonic clock (MonotonicMillis), so that a step of
    // the wall clock neither expires them early nor holds them back; what is stored or
    // sent (at_ms, issued_ms, the store's times) is wall time.
    int64_t adopt_deadline_ms = 0;
    int64_t last_persist_ms = 0;
    RateMeter rate;  // of the stage's progress (LiveProgress)
    // The stage's ranks split its units (StageSchema::ranks_share_work): its progress is
    // the sum of theirs, not rank 0's.
    bool shares_work = false;
    // How the attempt ended, set when it ends and kept until the store has committed
    // that: a failed write (a full disk) leaves the attempt here, as running as the store
    // still says it is, and every tick retries the same end. The first end wins; reports
    // that arrive meanwhile are ignored.
    struct End {
      std::string state;  // jobs::kReport* or kAttemptLost
      std::string reason;
      bool counts = false;
      int64_t at_ms = 0;
      int64_t logged_ms = 0;  // last time a failed commit was logged
    };
    std::optional<End> end;
  };

  // HandleRequest without the request count.
  jobs::ControlReplyMsg Answer(const jobs::ControlRequestMsg& r);
  jobs::ControlReplyMsg Submit(const jobs::ControlRequestMsg& r);
  jobs::ControlReplyMsg Cancel(const jobs::ControlRequestMsg& r);
  jobs::ControlReplyMsg StatusOf(const jobs::ControlRequestMsg& r);
  jobs::ControlReplyMsg List(const jobs::ControlRequestMsg& r);
  jobs::ControlReplyMsg Logs(const jobs::ControlRequestMsg& r);
  jobs::ControlReplyMsg Workers(const jobs::ControlRequestMsg& r);
  // A job's metric history per stage (docs/cli.md `wla3 metrics`).
  jobs::ControlReplyMsg Metrics(const jobs::ControlRequestMsg& r);
  // A job's artifact files and their bytes (jobs/artifact_transfer.h; scheduler_files.cc).
  jobs::ControlReplyMsg Files(const jobs::ControlRequestMsg& r);
  jobs::ControlReplyMsg Fetch(const jobs::ControlRequestMsg& r);
  // <artifact_dir>/<job_id> of a job the store knows. Errors: NotFound.
  Expected<std::string> JobDir(const std::string& job_id);

  // All below: mu_ held.
  void TickLocked(int64_t now);
  Status TrySchedule(const JobRecord& job, std::set<std::string>& free, int64_t now);
  // Ends a running attempt. `counts` says whether it uses up one of max_attempts. The
  // attempt leaves running_ only once the store has committed its end; until then it
  // returns the store's error and TickLocked retries (Running::end).
  Status EndAttempt(const std::string& attempt_id, const std::string& state,
                    const std::string& reason, bool counts, int64_t now);
  // Every rank succeeded: the stage succeeds, and the job with its last stage. Committed
  // like EndAttempt.
  Status CompleteAttempt(const std::string& attempt_id, int64_t now);
  // Writes an attempt's end (attempt, stage, job and one event at a.ended_ms) in one
  // transaction; only then forgets the attempt, republishes its job and wakes the
  // scheduling thread. On a failed write, nothing in memory changes.
  Status CommitEnd(const AttemptRecord& a, const StageRecord& st, const JobRecord& job,
                   const char* event_kind, const std::string& event);
  // Retries the end of every attempt whose end the store has not committed.
  void RetryUncommittedEnds();
  void SendAssignments(const JobRecord& job, const StageRecord& st, const AttemptRecord& a,
                       int64_t now);
  void SendCancel(const std::string& worker_id, const AttemptRecord& a);
  // A running rank's report, less its end (worker_reports.cc).
  void RecordRankProgress(Running& run, const jobs::AttemptReportMsg& r, int64_t now);
  void PublishJob(const std::string& job_id);
  std::set<std::string> BusyWorkers() const;
  std::string StageDir(const std::string& job_id, int index, const std::string& name) const;

  SchedulerOptions options_;
  JobStore* store_;
  jobs::CoordinatorTransport* transport_;

  std::mutex mu_;
  WorkerRegistry workers_;
  std::map<std::string, Running> running_;  // by attempt id
  uint64_t state_seq_ = 0;
  std::map<std::string, std::string> waiting_msg_;  // job -> last "waiting for" message
  std::map<std::string, int64_t> finishing_wait_since_;  // job -> when it began to wait (monotonic)

  std::mutex requests_mu_;
  std::map<std::pair<std::string, std::string>, uint64_t> request_counts_;

  std::atomic<bool> stop_{false};
  std::mutex tick_mu_;
  std::condition_variable tick_cv_;
  bool kick_ = false;
  std::thread thread_;
  bool started_ = false;
};

}  // namespace wla3::coordinator
