#include "wla3/worker/worker.h"

#include <unistd.h>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <thread>

#include <optional>

#include <nlohmann/json.hpp>

#include "wla3/common/check.h"
#include "wla3/common/log.h"
#include "wla3/jobs/path_rules.h"
#include "wla3/stages/metrics_log.h"

namespace wla3::worker {
namespace {
constexpr const char* kLog = "worker";

std::string HostName() {
  char buf[256] = {0};
  if (::gethostname(buf, sizeof(buf) - 1) != 0) return "unknown";
  return buf;
}
}  // namespace

Status WorkerOptions::Validate() const {
  if (worker_id.empty() || worker_id.size() > 128)
    return Status::InvalidArgument("worker id must have 1 to 128 characters (--name)");
  for (char c : worker_id)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.'))
      return Status::InvalidArgument("worker id '" + worker_id +
                                     "' breaks the rule [A-Za-z0-9_.-]{1,128}");
  if (progress_interval_ms < 0)
    return Status::InvalidArgument("Violated constraint: progress_interval_ms >= 0");
  if (cancel_grace_ms < 0)
    return Status::InvalidArgument("Violated constraint: cancel_grace_ms >= 0");
  if (max_job_artifact_bytes < 0)
    return Status::InvalidArgument("Violated constraint: max_job_artifact_bytes >= 0");
  if (max_artifact_bytes < 0)
    return Status::InvalidArgument("Violated constraint: max_artifact_bytes >= 0");
  if (quota_check_ms < 10)
    return Status::InvalidArgument("Violated constraint: quota_check_ms >= 10");
  return Status::Ok();
}

// Publishes one rank's progress: throttled for progress, immediate for logs and
// checkpoints. Thread-safe (the stage may report from several threads).
class Worker::AttemptReporter final : public stages::Reporter {
 public:
  AttemptReporter(Worker* w, const jobs::AssignmentMsg& a, std::string unit) : w_(w) {
    r_.attempt_id = a.attempt_id;
    r_.rank = a.rank;
    r_.worker_id = w->options_.worker_id;
    r_.job_id = a.job_id;
    r_.stage_index = a.stage_index;
    r_.unit = std::move(unit);
    r_.state = jobs::kReportRunning;
  }

  void Progress(int64_t step, int64_t total, const stages::Metrics& metrics) override {
    std::lock_guard<std::mutex> lock(mu_);
    r_.step = step;
    r_.total = total;
    nlohmann::json m = nlohmann::json::object();
    for (const auto& [k, v] : metrics)
      if (std::isfinite(v)) m[k] = v;
    r_.metrics_json = m.dump();
    int64_t now = MonotonicNanos();
    if (step >= total || now - last_ns_ >= w_->options_.progress_interval_ms * 1000000) {
      last_ns_ = now;
      PublishLocked();
    }
  }
  void Log(const std::string& line) override {
    WLA3_LOG(kInfo, kLog) << r_.attempt_id << " rank " << r_.rank << ": " << line;
    std::lock_guard<std::mutex> lock(mu_);
    r_.message = line.substr(0, 4096);
    PublishLocked();
  }
  void Checkpoint(int64_t step, const std::string& path) override {
    std::lock_guard<std::mutex> lock(mu_);
    r_.checkpoint_step = step;
    r_.checkpoint_path = path;
    PublishLocked();
  }
  void Start() {
    std::lock_guard<std::mutex> lock(mu_);
    PublishLocked();
  }
  void Final(const std::string& state, const std::string& message, const std::string& result) {
    std::lock_guard<std::mutex> lock(mu_);
    r_.state = state;
    r_.message = message.substr(0, 4096);
    r_.result_json = result;
    PublishLocked();
  }

 private:
  void PublishLocked() {
    r_.updated_ms = WallMillis();
    Status s = w_->transport_->PublishReport(r_);
    if (!s.ok()) {
      WLA3_LOG(kWarning, kLog) << "report for " << r_.attempt_id << ": " << s.ToString();
    }
  }

  Worker* w_;
  std::mutex mu_;
  jobs::AttemptReportMsg r_;
  int64_t last_ns_ = 0;
};

Worker::Worker(WorkerOptions options, jobs::WorkerTransport* transport,
               const stages::StageRegistry* registry)
    : options_(std::move(options)), transport_(transport), registry_(registry) {
  WLA3_CHECK(transport_ != nullptr);
  WLA3_CHECK(registry_ != nullptr);
  if (options_.host.empty()) options_.host = HostName();
  if (options_.cores == 0) options_.cores = std::max(1u, std::thread::hardware_concurrency());
}

Worker::~Worker() {
  // A thread that outlives its cancellation cannot be joined: std::thread's destructor
  // then ends the process, which is what an in-process owner needs to hear.
  if (!Stop()) WLA3_LOG(kError, kLog) << "destroying a worker whose attempt is still running";
}

Status Worker::Start() {
  WLA3_RETURN_IF_ERROR(options_.Validate());
  started_ms_ = WallMillis();
  jobs::WorkerTransport::Handlers h;
  h.on_assignment = [this](const jobs::AssignmentMsg& a) { OnAssignment(a); };
  WLA3_RETURN_IF_ERROR(transport_->Start(options_.worker_id, std::move(h)));
  std::lock_guard<std::mutex> lock(mu_);
  PublishStatusLocked();
  WLA3_LOG(kInfo, kLog) << "worker " << options_.worker_id << " ready (" << options_.host << ", "
                        << options_.cores << " cores)";
  return Status::Ok();
}

void Worker::PublishStatusLocked() {
  jobs::WorkerStatusMsg s;
  s.worker_id = options_.worker_id;
  s.host = options_.host;
  s.cores = options_.cores;
  s.pid = int32_t(::getpid());
  s.state = state_;
  s.started_ms = started_ms_;
  s.updated_ms = WallMillis();
  if (!current_attempt_.empty()) {
    s.job_id = current_.job_id;
    s.attempt_id = current_.attempt_id;
    s.stage_index = current_.stage_index;
    s.rank = current_.rank;
  }
  Status st = transport_->PublishStatus(s);
  if (!st.ok()) {
    WLA3_LOG(kWarning, kLog) << "publishing status: " << st.ToString();
  }
}

void Worker::ReportFinal(const jobs::AssignmentMsg& a, const std::string& state,
                         const std::string& message, const std::string& result) {
  AttemptReporter r(this, a, "");
  r.Final(state, message, result);
}

void Worker::OnAssignment(const jobs::AssignmentMsg& a) {
  std::thread old;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stopped_) return;
    if (a.action == "cancel") {
      if (a.attempt_id == current_attempt_ && cancel_) {
        WLA3_LOG(kInfo, kLog) << "cancelling " << a.attempt_id << " on request";
        cancel_reason_ = jobs::kReportCancelled;
        cancel_->Cancel();
      }
      return;
    }
    if (a.action != "run") {
      WLA3_LOG(kWarning, kLog) << "ignoring an assignment with action '" << a.action << "'";
      return;
    }
    // Transient-local replays deliver the latest assignment again: never run twice.
    if (finished_set_.count(a.attempt_id) || a.attempt_id == current_attempt_) return;
    if (draining_ || !current_attempt_.empty()) {
      std::string why = draining_
                            ? "worker " + options_.worker_id + " is draining"
                            : "worker " + options_.worker_id + " is busy with " + current_attempt_;
      finished_.push_back(a.attempt_id);
      finished_set_.insert(a.attempt_id);
      ReportFinal(a, draining_ ? jobs::kReportHandedBack : jobs::kReportFailed, why, "");
      return;
    }
    current_attempt_ = a.attempt_id;
    current_ = a;
    cancel_ = std::make_shared<stages::CancellationToken>();
    cancel_reason_ = jobs::kReportCancelled;
    state_ = jobs::kWorkerBusy;
    PublishStatusLocked();
    old = std::move(runner_);
    runner_ = std::thread([this, a, c = cancel_] { RunAttempt(a, c); });
  }
  if (old.joinable()) old.join();
}

namespace {
// A job's folder: the parent of its stages' artifact folders (<artifacts>/<job>/<stage>).
std::string JobDirOf(const std::string& artifact_dir) {
  return std::filesystem::path(artifact_dir).parent_path().string();
}
}  // namespace

// Every path option of the stage, resolved as the stage will resolve it and with its
// symlinks followed, must lie inside the job's folder or a data root of this worker
// (jobs/path_rules.h): the coordinator checked the spec's text, this checks the disk.
Status Worker::CheckPaths(const jobs::StageSchema& schema, const jobs::StageOptions& options,
                          const std::string& artifact_dir) const {
  const std::string job_dir = JobDirOf(artifact_dir);
  for (const auto& o : schema.options) {
    if (!o.path) continue;
    for (const std::string& path : stages::ResolvePaths(artifact_dir, options.GetString(o.name))) {
      Status s = jobs::CheckResolvedPath(path, job_dir, options_.paths);
      if (!s.ok()) return Status::InvalidArgument("option " + o.name + ": " + s.message());
    }
  }
  return Status::Ok();
}

namespace {

// Bytes of the regular files under `dir` (links not followed; unreadable entries skipped).
int64_t FolderBytes(const std::string& dir) {
  namespace fs = std::filesystem;
  int64_t total = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(dir, fs::directory_options::skip_permission_denied, ec),
       end;
       !ec && it != end; it.increment(ec)) {
    std::error_code e;
    if (it->is_regular_file(e) && !it->is_symlink(e)) {
      const auto n = it->file_size(e);
      if (!e) total += static_cast<int64_t>(n);
    }
  }
  return total;
}

// Watches a job's artifact folder while an attempt runs, and every kTotalEvery checks
// the artifacts of all jobs (the folder above it): past WorkerOptions::
// max_job_artifact_bytes, or past max_artifact_bytes while this job's folder grew by
// more than kTotalGrowth since the last look at the total, it records why and cancels
// the attempt. So when the total is over, the jobs that are filling the disk (with
// checkpoints, episodes, videos) are stopped, and the others, which only read or add a
// log line and a metric row now and then, go on.
class QuotaWatch {
 public:
  static constexpr int kTotalEvery = 5;
  static constexpr int64_t kTotalGrowth = int64_t{1} << 20;

  QuotaWatch(std::string job_dir, int64_t job_limit, int64_t total_limit, int64_t period_ms,
             std::shared_ptr<stages::CancellationToken> cancel)
      : job_dir_(std::move(job_dir)), job_limit_(job_limit), total_limit_(total_limit) {
    if (job_limit_ <= 0 && total_limit_ <= 0) return;
    // Measured before the stage starts, so that all it adds counts as growth.
    const int64_t job_at_start = total_limit_ > 0 ? FolderBytes(job_dir_) : 0;
    thread_ = std::thread([this, period_ms, cancel, job_at_start] {
      const std::string root = std::filesystem::path(job_dir_).parent_path().string();
      int64_t job_at_last_total = job_at_start;
      std::unique_lock<std::mutex> lock(mu_);
      for (int check = 1;
           !cv_.wait_for(lock, std::chrono::milliseconds(period_ms), [&] { return done_; });
           ++check) {
        lock.unlock();
        const int64_t job = FolderBytes(job_dir_);
        std::string why;
        if (job_limit_ > 0 && job > job_limit_) {
          why = "the job's artifacts (" + job_dir_ + ") hold " + std::to_string(job) +
                " bytes, more than this worker allows a job (" + std::to_string(job_limit_) +
                " bytes, wla3-worker --max-job-artifact-gib)";
        } else if (total_limit_ > 0 && check % kTotalEvery == 0) {
          const int64_t total = FolderBytes(root);
          if (total > total_limit_ && job - job_at_last_total > kTotalGrowth) {
            why = "the artifacts of all jobs (" + root + ") hold " + std::to_string(total) +
                  " bytes, more than this worker allows in total (" + std::to_string(total_limit_) +
                  " bytes, wla3-worker --max-artifact-gib), and this job's (" + job_dir_ +
                  ") grew by " + std::to_string(job - job_at_last_total) +
                  " bytes since the last look";
          }
          job_at_last_total = job;
        }
        lock.lock();
        if (!why.empty()) {
          reason_ = std::move(why);
          cancel->Cancel();
          return;
        }
      }
    });
  }
  ~QuotaWatch() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      done_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }
  // Why the attempt was stopped; empty when the quota did not stop it.
  std::string reason() {
    std::lock_guard<std::mutex> lock(mu_);
    return reason_;
  }

 private:
  std::string job_dir_;
  int64_t job_limit_;
  int64_t total_limit_;
  std::mutex mu_;
  std::condition_variable cv_;
  bool done_ = false;
  std::string reason_;
  std::thread thread_;
};

}  // namespace

void Worker::RunAttempt(jobs::AssignmentMsg a, std::shared_ptr<stages::CancellationToken> cancel) {
  WLA3_LOG(kInfo, kLog) << "running " << a.attempt_id << " (" << a.stage_kind << ", rank " << a.rank
                        << " of " << a.world << ")";
  const jobs::StageSchema* schema = jobs::FindStageSchema(a.stage_kind);
  AttemptReporter reporter(this, a, schema ? schema->step_unit : "step");
  reporter.Start();
  std::string final_state = jobs::kReportSucceeded;
  std::string message;
  std::string result;
  auto fail = [&](const Status& s) {
    final_state = jobs::kReportFailed;
    message = s.ToString();
  };
  if (schema == nullptr) {
    fail(Status::NotFound("no schema for stage kind '" + a.stage_kind + "' in this worker"));
  } else if (a.rank < 0 || a.rank >= a.world || size_t(a.world) != a.peers.size()) {
    fail(Status::InvalidArgument("assignment has rank " + std::to_string(a.rank) + " of world " +
                                 std::to_string(a.world) + " with " +
                                 std::to_string(a.peers.size()) + " peers"));
  } else {
    auto options = jobs::StageOptions::FromJson(a.options_json, *schema);
    auto stage = registry_->Create(a.stage_kind);
    Status confined = options.ok() ? CheckPaths(*schema, *options, a.artifact_dir) : Status::Ok();
    if (!options.ok()) {
      fail(options.status());
    } else if (!confined.ok()) {
      fail(confined);
    } else if (!stage.ok()) {
      fail(stage.status());
    } else {
      stages::StageContext ctx;
      ctx.attempt.job_id = a.job_id;
      ctx.attempt.attempt_id = a.attempt_id;
      ctx.attempt.stage_index = int(a.stage_index);
      ctx.attempt.stage_name = a.stage_name;
      ctx.attempt.stage_kind = a.stage_kind;
      ctx.attempt.worker_id = options_.worker_id;
      ctx.attempt.rank = a.rank;
      ctx.attempt.world = a.world;
      ctx.attempt.generation = a.generation;
      ctx.attempt.peers = a.peers;
      ctx.attempt.seed = a.seed;
      ctx.attempt.artifact_dir = a.artifact_dir;
      ctx.attempt.resume_path = a.resume_path;
      ctx.attempt.resume_step = a.resume_step;
      ctx.options = std::move(*options);
      ctx.reporter = &reporter;
      // Every stage leaves a metric history (metrics.jsonl); for those that write none
      // of their own, rank 0's progress reports are it.
      std::optional<stages::ProgressHistoryReporter> history;
      if (a.rank == 0 && !schema->writes_metrics_history) {
        auto log = stages::MetricsLog::Open(a.artifact_dir + "/metrics.jsonl", a.resume_step, 1);
        if (log.ok()) {
          history.emplace(&reporter, std::move(*log));
          ctx.reporter = &*history;
        } else {
          reporter.Log(log.status().ToString() + "; no metric history is written");
        }
      }
      ctx.cancel = cancel.get();
      ctx.echo = [this](const jobs::EchoRequestMsg& r, Deadline d) {
        return transport_->Echo(r, d);
      };
      ctx.open_transport = collective::TransportFactoryFor(options_.dds);
      ctx.host = options_.host;
      ctx.cores = options_.cores;
      Expected<std::string> out = Status::Internal("stage did not run");
      std::string over_quota;
      {
        QuotaWatch quota(JobDirOf(a.artifact_dir), options_.max_job_artifact_bytes,
                         options_.max_artifact_bytes, options_.quota_check_ms, cancel);
        try {
          out = (*stage)->Run(ctx);
        } catch (const std::exception& e) {
          out = Status::Internal(std::string("stage ") + a.stage_kind + " threw: " + e.what());
        }
        over_quota = quota.reason();
      }
      if (!over_quota.empty()) {
        // Not a cancellation: the attempt failed, with the reason.
        fail(Status::FailedPrecondition(over_quota));
        std::lock_guard<std::mutex> lock(mu_);
        cancel_reason_ = jobs::kReportFailed;
      } else if (out.ok()) {
        result = *out;
      } else {
        fail(out.status());
      }
    }
  }
  if (cancel->cancelled() && final_state != jobs::kReportSucceeded) {
    std::lock_guard<std::mutex> lock(mu_);
    final_state = cancel_reason_;
  }
  WLA3_LOG(kInfo, kLog) << a.attempt_id << " rank " << a.rank << " " << final_state
                        << (message.empty() ? "" : ": " + message);
  reporter.Final(final_state, message, result);
  std::lock_guard<std::mutex> lock(mu_);
  finished_.push_back(a.attempt_id);
  finished_set_.insert(a.attempt_id);
  while (finished_.size() > 1000) {
    finished_set_.erase(finished_.front());
    finished_.pop_front();
  }
  current_attempt_.clear();
  cancel_.reset();
  state_ = draining_ ? jobs::kWorkerDraining : jobs::kWorkerIdle;
  if (!stopped_) PublishStatusLocked();
  idle_cv_.notify_all();
}

bool Worker::Drain(Deadline deadline) {
  std::unique_lock<std::mutex> lock(mu_);
  draining_ = true;
  state_ = current_attempt_.empty() ? jobs::kWorkerDraining : state_;
  PublishStatusLocked();
  WLA3_LOG(kInfo, kLog) << "draining"
                        << (current_attempt_.empty() ? "" : ": waiting for " + current_attempt_);
  if (idle_cv_.wait_until(lock, deadline.at(), [&] { return current_attempt_.empty(); }))
    return true;
  WLA3_LOG(kWarning, kLog) << "drain deadline passed: handing " << current_attempt_ << " back";
  cancel_reason_ = jobs::kReportHandedBack;
  if (cancel_) cancel_->Cancel();
  // A stage checks its token between units of work; give it a bounded time to stop.
  idle_cv_.wait_for(lock, std::chrono::milliseconds(options_.cancel_grace_ms),
                    [&] { return current_attempt_.empty(); });
  return false;
}

bool Worker::Stop() {
  std::thread runner;
  {
    std::unique_lock<std::mutex> lock(mu_);
    if (stopped_) return true;
    if (cancel_) {
      cancel_reason_ = jobs::kReportCancelled;
      cancel_->Cancel();
    }
    if (!idle_cv_.wait_for(lock, std::chrono::milliseconds(options_.cancel_grace_ms),
                           [&] { return current_attempt_.empty(); })) {
      WLA3_LOG(kError, kLog) << "attempt " << current_attempt_ << " did not stop within "
                             << options_.cancel_grace_ms << " ms of its cancellation";
      return false;
    }
    stopped_ = true;
    runner = std::move(runner_);
  }
  if (runner.joinable()) runner.join();
  transport_->Stop();
  return true;
}

std::string Worker::state() const {
  std::lock_guard<std::mutex> lock(mu_);
  return state_;
}

std::vector<std::string> Worker::finished_attempts() const {
  std::lock_guard<std::mutex> lock(mu_);
  return {finished_.begin(), finished_.end()};
}

}  // namespace wla3::worker
