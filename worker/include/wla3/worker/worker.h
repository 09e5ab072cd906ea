// A wla3 worker: announces itself (host, cores, idle/busy/draining), takes assignments
// addressed to it, runs each attempt's rank through the Stage interface on a thread of
// its own, and reports progress, checkpoints and the result. One attempt at a time.
//
//   Worker w(opts, transport.get(), &stages::StageRegistry::Builtin());
//   WLA3_RETURN_IF_ERROR(w.Start());
//   ...
//   w.Drain(Deadline::InMillis(30000));   // SIGTERM: finish or hand back, then
//   w.Stop();
//
// Thread-safety: public methods may be called from any thread.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "wla3/jobs/path_rules.h"
#include "wla3/jobs/transport.h"
#include "wla3/stages/stage_registry.h"

namespace wla3::worker {

struct WorkerOptions {
  // Unique in the cluster: [A-Za-z0-9_.-]{1,128}. REQUIRED.
  std::string worker_id;
  std::string host;    // Default: gethostname()
  uint32_t cores = 0;  // Default: std::thread::hardware_concurrency()
  // Least time between two progress reports of a running attempt. Unit: ms.
  // Default: 200. REQUIRES: >= 0.
  int64_t progress_interval_ms = 200;
  // How long a cancelled attempt's thread may take to stop, in Drain() and Stop().
  // Unit: ms. Default: 30000. REQUIRES: >= 0.
  int64_t cancel_grace_ms = 30000;
  // The worker's DDS settings, handed to stages (nullptr: no DDS). Not owned.
  const dds::ParticipantOptions* dds = nullptr;
  // Where a stage's absolute path options may point (jobs/path_rules.h), besides the
  // job's own folder. Default: none.
  jobs::PathRoots paths;
  // The most a job's artifact folder may hold while one of its attempts runs here,
  // measured every quota_check_ms: past it the attempt is stopped and fails with the
  // sizes and the limit (so the job fails once its attempts are spent, and other jobs go
  // on). Unit: bytes. 0: no limit. Default: 256 GiB. REQUIRES: >= 0.
  int64_t max_job_artifact_bytes = int64_t{256} << 30;
  // The most the artifacts of all jobs together (the folder that holds the job folders)
  // may hold, measured every 5 quota checks while an attempt runs here: past it, an
  // attempt whose job folder grew by more than 1 MiB since the last measure is stopped
  // and fails with the sizes and the limit, while attempts that only read (or add a log
  // line) go on. Unit: bytes. 0: no limit.
  // Default: 1 TiB. REQUIRES: >= 0.
  int64_t max_artifact_bytes = int64_t{1} << 40;
  // Unit: ms. Default: 2000. REQUIRES: >= 10.
  int64_t quota_check_ms = 2000;

  Status Validate() const;
};

class Worker {
 public:
  // `transport` and `registry` must outlive the Worker.
  Worker(WorkerOptions options, jobs::WorkerTransport* transport,
         const stages::StageRegistry* registry);
  ~Worker();  // Stop()
  Worker(const Worker&) = delete;
  Worker& operator=(const Worker&) = delete;

  Status Start();
  // Stops taking work and waits until the running attempt ends or `deadline` passes;
  // then cancels it and reports it handed back. Returns true if nothing was handed back.
  bool Drain(Deadline deadline);
  // Cancels any running attempt (reported cancelled) and stops the transport. Waits at
  // most cancel_grace_ms for the attempt's thread; false when it is still running then (a stage
  // that ignores its token, or a library call that never returns): the worker is left
  // as it is, and the caller must end the process rather than destroy it.
  bool Stop();

  // "idle", "busy" or "draining".
  std::string state() const;
  // Attempts this worker has finished (any outcome), oldest first, at most 1000.
  std::vector<std::string> finished_attempts() const;

 private:
  class AttemptReporter;

  void OnAssignment(const jobs::AssignmentMsg& a);
  void RunAttempt(jobs::AssignmentMsg a, std::shared_ptr<stages::CancellationToken> cancel);
  Status CheckPaths(const jobs::StageSchema& schema, const jobs::StageOptions& options,
                    const std::string& artifact_dir) const;
  void PublishStatusLocked();
  void ReportFinal(const jobs::AssignmentMsg& a, const std::string& state,
                   const std::string& message, const std::string& result);

  WorkerOptions options_;
  jobs::WorkerTransport* transport_;
  const stages::StageRegistry* registry_;
  int64_t started_ms_ = 0;

  mutable std::mutex mu_;
  std::string state_ = jobs::kWorkerIdle;
  bool draining_ = false;
  bool stopped_ = false;
  std::string current_attempt_;
  jobs::AssignmentMsg current_;
  std::shared_ptr<stages::CancellationToken> cancel_;
  std::string cancel_reason_;  // "cancelled" or "handed_back"
  std::deque<std::string> finished_;
  std::set<std::string> finished_set_;
  std::thread runner_;
  std::condition_variable idle_cv_;
};

}  // namespace wla3::worker
