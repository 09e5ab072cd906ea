// The scheduler's side of the workers (scheduler.h): their status and losses, their
// attempt reports, echo, and the job state it publishes from them. The attempt state
// machine these feed (placement, ends, commits) is scheduler.cc's.
#include <filesystem>

#include "scheduler_views.h"
#include "wla3/common/clock.h"
#include "wla3/common/log.h"
#include "wla3/coordinator/scheduler.h"

namespace wla3::coordinator {

using views::kLog;
using views::LiveProgress;
using views::ValidId;

void Scheduler::HandleWorkerStatus(const jobs::WorkerStatusMsg& s) {
  if (s.version != jobs::kControlVersion || !ValidId(s.worker_id, 128)) {
    WLA3_LOG(kWarning, kLog) << "dropping a worker status with version " << s.version
                             << " or a bad worker id";
    return;
  }
  std::lock_guard<std::mutex> lock(mu_);
  int64_t now = WallMillis();
  if (workers_.Update(s, now)) {
    WLA3_LOG(kInfo, kLog) << "worker " << s.worker_id << " joined (" << s.host << ", " << s.cores
                          << " cores)";
  }
  std::vector<std::pair<std::string, std::string>> lost;
  for (auto& [id, r] : running_) {
    for (const auto& rk : r.rec.ranks) {
      if (rk.worker_id != s.worker_id) continue;
      if (s.attempt_id == id && s.rank == rk.rank) {
        r.unclaimed.erase(rk.rank);  // adopted after a restart
        r.incarnation.emplace(s.worker_id, s.started_ms);
      } else if (auto placed = r.incarnation.find(s.worker_id);
                 placed != r.incarnation.end() && placed->second != s.started_ms) {
        // Another process under the worker's name (its start time, on its own clock, is
        // not the one it had when it took the rank): a new incarnation that never ran (or
        // forgot) its rank. Compared for equality, never against this host's clock, so
        // that hosts whose clocks disagree are not taken for restarted ones.
        lost.emplace_back(id, "worker " + s.worker_id + " restarted while holding rank " +
                                  std::to_string(rk.rank));
      }
    }
  }
  for (auto& [id, why] : lost) {
    Status st = EndAttempt(id, kAttemptLost, why, true, now);
    if (!st.ok()) {
      WLA3_LOG(kError, kLog) << st.ToString();
    }
  }
  if (s.state == jobs::kWorkerBusy && !s.attempt_id.empty() && !running_.count(s.attempt_id)) {
    // Running something this coordinator does not consider running (ended or
    // rescheduled while it was away): tell it to stop.
    AttemptRecord a;
    a.id = s.attempt_id;
    a.job_id = s.job_id;
    a.stage_index = int(s.stage_index);
    SendCancel(s.worker_id, a);
  }
  std::lock_guard<std::mutex> tl(tick_mu_);
  kick_ = true;
  tick_cv_.notify_all();
}

void Scheduler::HandleWorkerLost(const std::string& worker_id) {
  std::lock_guard<std::mutex> lock(mu_);
  int64_t now = WallMillis();
  if (workers_.MarkLost(worker_id, now)) {
    WLA3_LOG(kWarning, kLog) << "worker " << worker_id << " lost (liveliness lease expired)";
  }
  std::vector<std::string> hit;
  for (auto& [id, r] : running_)
    for (const auto& rk : r.rec.ranks)
      if (rk.worker_id == worker_id && rk.state == jobs::kReportRunning) hit.push_back(id);
  for (const auto& id : hit) {
    Status s =
        EndAttempt(id, kAttemptLost, "worker " + worker_id + " lost (liveliness)", true, now);
    if (!s.ok()) {
      WLA3_LOG(kError, kLog) << s.ToString();
    }
  }
}

// What a rank's report says besides its end: a stage's log line (an event, for `wla3
// logs`), the rank's progress and metrics, rank 0's metric history, and the stage's
// live progress and newest checkpoint in the store (persisted at most every
// progress_persist_ms, a checkpoint at once).
void Scheduler::RecordRankProgress(Running& run, const jobs::AttemptReportMsg& r, int64_t now) {
  RankRecord& rk = run.rec.ranks[size_t(r.rank)];
  if (r.state == jobs::kReportRunning && !r.message.empty() && r.message != rk.message) {
    // A stage's log line becomes an event, so `wla3 logs` shows it.
    Status s = store_->AddEvent(
        r.job_id, "log",
        "rank " + std::to_string(r.rank) + " (" + r.worker_id + "): " + r.message.substr(0, 4096),
        now);
    if (!s.ok()) {
      WLA3_LOG(kError, kLog) << s.ToString();
    }
  }
  rk.step = r.step;
  rk.total = r.total;
  rk.metrics_json = r.metrics_json;
  rk.message = r.message;
  if (r.rank == 0 && !r.metrics_json.empty() && r.metrics_json != "{}") {
    // The stage's metric history (`wla3 metrics`), bounded per stage.
    MetricRow row{run.rec.stage_index, r.step, now, r.metrics_json.substr(0, 64 * 1024)};
    auto added = store_->AddMetricRow(r.job_id, row, options_.metric_rows_per_stage,
                                      /*keep=*/r.state != jobs::kReportRunning);
    if (!added.ok()) {
      WLA3_LOG(kError, kLog) << added.status().ToString();
    }
  }

  const bool progress = r.rank == 0 || run.shares_work;
  if (progress || r.state != jobs::kReportRunning || !r.checkpoint_path.empty()) {
    auto stages = store_->GetStages(r.job_id);
    if (!stages.ok() || size_t(run.rec.stage_index) >= stages->size()) return;
    StageRecord st = (*stages)[size_t(run.rec.stage_index)];
    bool dirty = false;
    if (progress) {
      const auto [step, total] = LiveProgress(run.rec.ranks, run.shares_work);
      run.rate.Add(MonotonicMillis(), step);
      st.step = step;
      st.total = total;
      if (!r.unit.empty()) st.unit = r.unit;
      // Metrics stay rank 0's (a shared-work stage's ranks report their own shares).
      if (r.rank == 0) st.metrics_json = r.metrics_json.empty() ? "{}" : r.metrics_json;
      if (MonotonicMillis() - run.last_persist_ms >= options_.progress_persist_ms) dirty = true;
    }
    if (r.rank == 0 && !r.checkpoint_path.empty() && r.checkpoint_step > st.checkpoint_step) {
      st.checkpoint_path = r.checkpoint_path;
      st.checkpoint_step = r.checkpoint_step;
      ArtifactRecord art;
      art.job_id = r.job_id;
      art.stage_index = run.rec.stage_index;
      art.attempt_id = r.attempt_id;
      art.kind = "checkpoint";
      art.path = r.checkpoint_path;
      art.producer = r.worker_id;
      art.created_ms = now;
      std::error_code ec;
      auto size = std::filesystem::file_size(r.checkpoint_path, ec);
      art.size = ec ? -1 : int64_t(size);
      Status s = store_->AddArtifact(art);
      if (!s.ok()) {
        WLA3_LOG(kError, kLog) << s.ToString();
      }
      dirty = true;
    }
    if (dirty) {
      run.last_persist_ms = MonotonicMillis();
      Status s = store_->UpdateStage(st);
      if (!s.ok()) {
        WLA3_LOG(kError, kLog) << s.ToString();
      }
    }
  }
}

void Scheduler::HandleReport(const jobs::AttemptReportMsg& r) {
  if (r.version != jobs::kControlVersion) {
    WLA3_LOG(kWarning, kLog) << "dropping an attempt report with version " << r.version;
    return;
  }
  std::lock_guard<std::mutex> lock(mu_);
  int64_t now = WallMillis();
  auto it = running_.find(r.attempt_id);
  if (it == running_.end()) {
    // A report for an attempt that is not running here (finished, rescheduled, or a
    // replay from before a restart). A rank that still runs it must stop.
    if (r.state == jobs::kReportRunning) {
      const WorkerInfo* w = workers_.Find(r.worker_id);
      if (w && w->alive && w->status.attempt_id == r.attempt_id) {
        AttemptRecord a;
        a.id = r.attempt_id;
        a.job_id = r.job_id;
        a.stage_index = int(r.stage_index);
        SendCancel(r.worker_id, a);
      }
    }
    return;
  }
  Running& run = it->second;
  if (run.end) return;  // ended; only its record in the store is outstanding
  if (r.rank < 0 || size_t(r.rank) >= run.rec.ranks.size() ||
      run.rec.ranks[size_t(r.rank)].worker_id != r.worker_id) {
    WLA3_LOG(kWarning, kLog) << "dropping a report for " << r.attempt_id << " rank " << r.rank
                             << " from " << r.worker_id << ": not that rank's worker";
    return;
  }
  run.unclaimed.erase(r.rank);
  RankRecord& rk = run.rec.ranks[size_t(r.rank)];
  if (rk.state != jobs::kReportRunning) return;  // already final
  RecordRankProgress(run, r, now);

  if (r.state == jobs::kReportSucceeded) {
    rk.state = jobs::kReportSucceeded;
    rk.result_json = r.result_json;
    bool all = true;
    for (const auto& x : run.rec.ranks) all = all && x.state == jobs::kReportSucceeded;
    if (all) {
      Status s = CompleteAttempt(r.attempt_id, now);
      if (!s.ok()) {
        WLA3_LOG(kError, kLog) << s.ToString();
      }
      return;
    }
    Status s = store_->UpdateAttempt(run.rec);
    if (!s.ok()) {
      WLA3_LOG(kError, kLog) << s.ToString();
    }
  } else if (r.state == jobs::kReportFailed || r.state == jobs::kReportCancelled) {
    rk.state = r.state;
    std::string why = "rank " + std::to_string(r.rank) + " on " + r.worker_id + " " + r.state +
                      (r.message.empty() ? "" : ": " + r.message);
    Status s = EndAttempt(r.attempt_id, jobs::kReportFailed, why, true, now);
    if (!s.ok()) {
      WLA3_LOG(kError, kLog) << s.ToString();
    }
    return;
  } else if (r.state == jobs::kReportHandedBack) {
    rk.state = r.state;
    Status s = EndAttempt(r.attempt_id, jobs::kReportHandedBack,
                          "rank " + std::to_string(r.rank) + " handed back by " + r.worker_id +
                              (r.message.empty() ? "" : ": " + r.message),
                          /*counts=*/false, now);
    if (!s.ok()) {
      WLA3_LOG(kError, kLog) << s.ToString();
    }
    return;
  }
  // Where the ranks share the units, every rank's report moves the bar.
  if (r.rank == 0 || run.shares_work) PublishJob(r.job_id);
}

jobs::EchoReplyMsg Scheduler::HandleEcho(const jobs::EchoRequestMsg& r) {
  jobs::EchoReplyMsg out;
  out.request_id = r.request_id;
  out.client_id = r.client_id;
  out.received_bytes = uint32_t(r.payload.size());
  if (r.echo_payload) out.payload = r.payload;
  return out;
}

void Scheduler::PublishJob(const std::string& job_id) {
  auto job = store_->GetJob(job_id);
  if (!job.ok()) return;
  auto stages = store_->GetStages(job_id);
  if (!stages.ok()) return;
  jobs::JobStateMsg m;
  m.job_id = job->id;
  m.name = job->name;
  m.state = job->state;
  m.message = job->message;
  m.result_json = job->result_json;
  m.stage_count = uint32_t(stages->size());
  m.updated_ms = job->updated_ms;
  m.seq = ++state_seq_;
  const StageRecord* cur = nullptr;
  for (const auto& s : *stages) {
    cur = &s;
    if (s.state != kJobSucceeded) break;
  }
  if (cur != nullptr) {
    m.stage_index = uint32_t(cur->index);
    m.stage_name = cur->name;
    m.stage_state = cur->state;
    m.step = cur->step;
    m.total = cur->total;
    m.unit = cur->unit;
    m.metrics_json = cur->metrics_json;
    for (const auto& [id, r] : running_) {
      if (r.rec.job_id != job_id) continue;
      m.rate = r.rate.rate();
      // The live progress, summed over the ranks where they share the stage's units:
      // rank 0's alone would flip the bar between its share and the whole.
      const auto [step, total] = LiveProgress(r.rec.ranks, r.shares_work);
      if (total > 0) {
        m.step = step;
        m.total = total;
      }
      const RankRecord& r0 = r.rec.ranks.front();
      if (!r0.metrics_json.empty()) m.metrics_json = r0.metrics_json;
    }
  }
  Status s = transport_->PublishJobState(m);
  if (!s.ok()) {
    WLA3_LOG(kWarning, kLog) << "publishing job state: " << s.ToString();
  }
}

}  // namespace wla3::coordinator
