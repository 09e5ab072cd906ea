#include "wla3/coordinator/scheduler.h"

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "scheduler_views.h"
#include "wla3/common/check.h"
#include "wla3/common/clock.h"
#include "wla3/common/log.h"
#include "wla3/jobs/stage_schema.h"

namespace wla3::coordinator {

using views::AttemptJson;
using views::kLog;
using views::LiveProgress;
using views::ValidId;

Status SchedulerOptions::Validate() const {
  if (artifact_dir.empty())
    return Status::InvalidArgument("SchedulerOptions::artifact_dir is required (--artifacts)");
  if (adopt_grace_ms < 100 || adopt_grace_ms > 3600000)
    return Status::InvalidArgument(
        "Violated constraint: SchedulerOptions::adopt_grace_ms in [100, 3600000]");
  if (finishing_grace_ms < 0 || finishing_grace_ms > 60000)
    return Status::InvalidArgument(
        "Violated constraint: SchedulerOptions::finishing_grace_ms in [0, 60000]");
  if (metric_rows_per_stage < 4 || metric_rows_per_stage > 1000000)
    return Status::InvalidArgument(
        "Violated constraint: SchedulerOptions::metric_rows_per_stage in [4, 1000000]");
  if (tick_ms < 10 || tick_ms > 10000)
    return Status::InvalidArgument("Violated constraint: SchedulerOptions::tick_ms in [10, 10000]");
  if (progress_persist_ms < 0)
    return Status::InvalidArgument(
        "Violated constraint: SchedulerOptions::progress_persist_ms >= 0");
  if (max_events_per_job < 2)
    return Status::InvalidArgument(
        "Violated constraint: SchedulerOptions::max_events_per_job >= 2");
  if (max_unfinished_jobs < 1)
    return Status::InvalidArgument(
        "Violated constraint: SchedulerOptions::max_unfinished_jobs >= 1");
  if (max_request_bytes < 1024)
    return Status::InvalidArgument(
        "Violated constraint: SchedulerOptions::max_request_bytes >= 1024");
  return Status::Ok();
}

Scheduler::Scheduler(SchedulerOptions options, JobStore* store,
                     jobs::CoordinatorTransport* transport)
    : options_(std::move(options)), store_(store), transport_(transport) {
  WLA3_CHECK(store_ != nullptr);
  WLA3_CHECK(transport_ != nullptr);
  // Job-state sequence numbers must grow across restarts, so they start from the clock.
  state_seq_ = uint64_t(WallMillis()) * 1000;
}

Scheduler::~Scheduler() { Stop(); }

Status Scheduler::Start() {
  WLA3_RETURN_IF_ERROR(options_.Validate());
  store_->set_max_events_per_job(options_.max_events_per_job);
  std::error_code ec;
  std::filesystem::create_directories(options_.artifact_dir, ec);
  if (ec) return Status::IoError("artifact dir " + options_.artifact_dir + ": " + ec.message());
  {
    std::lock_guard<std::mutex> lock(mu_);
    WLA3_ASSIGN_OR_RETURN(auto running, store_->RunningAttempts());
    const int64_t steady = MonotonicMillis();
    for (auto& a : running) {
      Running r;
      for (const auto& rk : a.ranks) r.unclaimed.insert(rk.rank);
      r.adopt_deadline_ms = steady + options_.adopt_grace_ms;
      r.last_persist_ms = steady;
      WLA3_LOG(kInfo, kLog) << "attempt " << a.id << " was running before the restart; waiting "
                            << options_.adopt_grace_ms << " ms for its workers";
      auto stages = store_->GetStages(a.job_id);
      if (stages.ok() && a.stage_index >= 0 && size_t(a.stage_index) < stages->size()) {
        const jobs::StageSchema* schema =
            jobs::FindStageSchema((*stages)[size_t(a.stage_index)].kind);
        r.shares_work = schema && schema->ranks_share_work;
      }
      r.rec = std::move(a);
      running_[r.rec.id] = std::move(r);
    }
  }
  jobs::CoordinatorTransport::Handlers h;
  h.on_worker_status = [this](const jobs::WorkerStatusMsg& s) { HandleWorkerStatus(s); };
  h.on_worker_lost = [this](const std::string& id) { HandleWorkerLost(id); };
  h.on_report = [this](const jobs::AttemptReportMsg& r) { HandleReport(r); };
  h.on_request = [this](const jobs::ControlRequestMsg& r) { return HandleRequest(r); };
  h.on_echo = [this](const jobs::EchoRequestMsg& r) { return HandleEcho(r); };
  WLA3_RETURN_IF_ERROR(transport_->Start(std::move(h)));
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto jobs = store_->ListJobs(200, false);
    if (jobs.ok())
      for (const auto& j : *jobs) PublishJob(j.id);
  }
  started_ = true;
  thread_ = std::thread([this] {
    while (!stop_) {
      Tick();
      std::unique_lock<std::mutex> lock(tick_mu_);
      tick_cv_.wait_for(lock, std::chrono::milliseconds(options_.tick_ms),
                        [this] { return stop_.load() || kick_; });
      kick_ = false;
    }
  });
  return Status::Ok();
}

void Scheduler::Stop() {
  if (!started_) return;
  stop_ = true;
  {
    std::lock_guard<std::mutex> lock(tick_mu_);
    tick_cv_.notify_all();
  }
  if (thread_.joinable()) thread_.join();
  transport_->Stop();
  started_ = false;
}

void Scheduler::Tick() {
  std::lock_guard<std::mutex> lock(mu_);
  TickLocked(WallMillis());
}

std::set<std::string> Scheduler::BusyWorkers() const {
  std::set<std::string> busy;
  for (const auto& [id, r] : running_)
    for (const auto& rk : r.rec.ranks) busy.insert(rk.worker_id);
  return busy;
}

std::string Scheduler::StageDir(const std::string& job_id, int index,
                                const std::string& name) const {
  return (std::filesystem::path(options_.artifact_dir) / job_id /
          (std::to_string(index) + "-" + name))
      .string();
}

void Scheduler::RetryUncommittedEnds() {
  const int64_t steady = MonotonicMillis();
  std::vector<std::string> ended;
  for (const auto& [id, r] : running_)
    if (r.end) ended.push_back(id);
  for (const auto& id : ended) {
    const Running::End end = *running_.at(id).end;
    Status s = EndAttempt(id, end.state, end.reason, end.counts, end.at_ms);
    auto it = running_.find(id);
    if (s.ok() || it == running_.end()) continue;
    // A full disk fails every tick: say so every 10 s, not every 100 ms.
    if (steady - it->second.end->logged_ms >= 10000) {
      it->second.end->logged_ms = steady;
      WLA3_LOG(kError, kLog) << s.ToString();
    }
  }
}

void Scheduler::TickLocked(int64_t now) {
  RetryUncommittedEnds();
  const int64_t steady = MonotonicMillis();
  // Attempts left over from before a restart that nobody claimed in time.
  std::vector<std::pair<std::string, std::string>> expired;
  for (auto& [id, r] : running_) {
    if (!r.end && !r.unclaimed.empty() && steady >= r.adopt_deadline_ms) {
      int rank = *r.unclaimed.begin();
      expired.emplace_back(id, "no worker claimed rank " + std::to_string(rank) + " (" +
                                   r.rec.ranks[size_t(rank)].worker_id +
                                   ") after the coordinator restarted");
    }
  }
  for (auto& [id, why] : expired) {
    Status s = EndAttempt(id, kAttemptLost, why, /*counts=*/true, now);
    if (!s.ok()) {
      WLA3_LOG(kError, kLog) << "ending " << id << ": " << s.ToString();
    }
  }

  auto active = store_->ListJobs(0, /*active_only=*/true);
  if (!active.ok()) {
    WLA3_LOG(kError, kLog) << "listing jobs: " << active.status().ToString();
    return;
  }
  std::sort(active->begin(), active->end(),
            [](const JobRecord& a, const JobRecord& b) { return a.seq < b.seq; });
  std::set<std::string> busy = BusyWorkers();
  std::set<std::string> free;
  for (const auto& w : workers_.IdleWorkers())
    if (!busy.count(w)) free.insert(w);
  for (const auto& job : *active) {
    Status s = TrySchedule(job, free, now);
    if (!s.ok()) {
      WLA3_LOG(kError, kLog) << "scheduling " << job.id << ": " << s.ToString();
    }
  }
}

Status Scheduler::TrySchedule(const JobRecord& job, std::set<std::string>& free, int64_t now) {
  for (const auto& [id, r] : running_)
    if (r.rec.job_id == job.id) return Status::Ok();  // one attempt per job at a time
  WLA3_ASSIGN_OR_RETURN(auto stages, store_->GetStages(job.id));
  StageRecord* next = nullptr;
  for (auto& s : stages) {
    if (s.state != kJobSucceeded) {
      next = &s;
      break;
    }
  }
  if (next == nullptr || next->state != kStagePending) return Status::Ok();
  if (int(free.size()) < next->world_min) {
    std::string msg = "waiting for workers: stage " + next->name + " needs " +
                      std::to_string(next->world_min) + ", " + std::to_string(free.size()) +
                      " free of " + std::to_string(workers_.AliveCount()) + " alive";
    if (waiting_msg_[job.id] != msg) {
      waiting_msg_[job.id] = msg;
      JobRecord j = job;
      j.message = msg;
      j.updated_ms = now;
      WLA3_RETURN_IF_ERROR(store_->UpdateJob(j));
      PublishJob(job.id);
    }
    return Status::Ok();
  }
  waiting_msg_.erase(job.id);
  if (int(free.size()) < next->world_max) {
    // Alive workers that still report an attempt this coordinator no longer runs: they
    // have just sent its final report and are about to report idle.
    int finishing = 0;
    for (const WorkerInfo& w : workers_.All()) {
      if (w.alive && !free.count(w.status.worker_id) && w.status.state == jobs::kWorkerBusy &&
          !running_.count(w.status.attempt_id))
        ++finishing;
    }
    if (finishing > 0) {
      const int64_t steady = MonotonicMillis();
      const int64_t since = finishing_wait_since_.emplace(job.id, steady).first->second;
      if (steady - since < options_.finishing_grace_ms) return Status::Ok();
    }
  }
  finishing_wait_since_.erase(job.id);
  int world = std::min<int>(next->world_max, int(free.size()));
  std::vector<std::string> chosen(free.begin(), std::next(free.begin(), world));
  for (const auto& w : chosen) free.erase(w);

  Running run;
  const jobs::StageSchema* schema = jobs::FindStageSchema(next->kind);
  run.shares_work = schema && schema->ranks_share_work;
  AttemptRecord& a = run.rec;
  next->attempts_started += 1;
  a.number = next->attempts_started;
  a.generation = uint32_t(a.number);
  a.id = job.id + ".s" + std::to_string(next->index) + ".a" + std::to_string(a.number);
  a.job_id = job.id;
  a.stage_index = next->index;
  a.started_ms = now;
  for (int rank = 0; rank < world; ++rank) {
    RankRecord rk;
    rk.attempt_id = a.id;
    rk.rank = rank;
    rk.worker_id = chosen[size_t(rank)];
    a.ranks.push_back(rk);
    if (const WorkerInfo* w = workers_.Find(rk.worker_id))
      run.incarnation[rk.worker_id] = w->status.started_ms;
  }
  next->state = kJobRunning;
  next->message = "";
  if (next->started_ms == 0) next->started_ms = now;
  JobRecord j = job;
  j.state = kJobRunning;
  j.message = "";
  j.updated_ms = now;
  std::string placement;
  for (const auto& rk : a.ranks)
    placement +=
        (placement.empty() ? "" : ", ") + rk.worker_id + " (rank " + std::to_string(rk.rank) + ")";
  WLA3_RETURN_IF_ERROR(store_->Transaction([&]() -> Status {
    WLA3_RETURN_IF_ERROR(store_->InsertAttempt(a));
    WLA3_RETURN_IF_ERROR(store_->UpdateStage(*next));
    WLA3_RETURN_IF_ERROR(store_->UpdateJob(j));
    return store_->AddEvent(
        job.id, "attempt_started",
        "stage " + next->name + " attempt " + std::to_string(a.number) + " (" + a.id + ") on " +
            placement +
            (next->checkpoint_path.empty()
                 ? ""
                 : ", resuming from step " + std::to_string(next->checkpoint_step)),
        now);
  }));
  WLA3_LOG(kInfo, kLog) << "attempt " << a.id << " started on " << placement;

  run.last_persist_ms = MonotonicMillis();
  running_[a.id] = run;
  SendAssignments(job, *next, a, now);
  PublishJob(job.id);
  return Status::Ok();
}

// Sends each rank of a new attempt its assignment (the same message but for rank and
// worker). A send that fails is logged; it is not retried here.
void Scheduler::SendAssignments(const JobRecord& job, const StageRecord& st, const AttemptRecord& a,
                                int64_t now) {
  jobs::AssignmentMsg m;
  m.action = "run";
  m.attempt_id = a.id;
  m.job_id = job.id;
  m.stage_index = uint32_t(st.index);
  m.stage_name = st.name;
  m.stage_kind = st.kind;
  m.options_json = st.options_json;
  m.world = int(a.ranks.size());
  m.generation = a.generation;
  for (const auto& rk : a.ranks) m.peers.push_back(rk.worker_id);
  auto spec = jobs::ParseJobSpec(job.spec_yaml, job.spec_name);
  m.seed = spec.ok() ? spec->seed : 0;
  m.artifact_dir = StageDir(job.id, st.index, st.name);
  m.resume_path = st.checkpoint_path;
  m.resume_step = st.checkpoint_step;
  m.issued_ms = now;
  for (const auto& rk : a.ranks) {
    m.rank = rk.rank;
    m.worker_id = rk.worker_id;
    Status s = transport_->SendAssignment(m);
    if (!s.ok()) {
      WLA3_LOG(kWarning, kLog) << "assignment to " << m.worker_id << ": " << s.ToString();
    }
  }
}

void Scheduler::SendCancel(const std::string& worker_id, const AttemptRecord& a) {
  jobs::AssignmentMsg m;
  m.worker_id = worker_id;
  m.action = "cancel";
  m.attempt_id = a.id;
  m.job_id = a.job_id;
  m.stage_index = uint32_t(a.stage_index);
  m.issued_ms = WallMillis();
  Status s = transport_->SendAssignment(m);
  if (!s.ok()) {
    WLA3_LOG(kWarning, kLog) << "cancel to " << worker_id << ": " << s.ToString();
  }
}

Status Scheduler::EndAttempt(const std::string& attempt_id, const std::string& state_in,
                             const std::string& reason_in, bool counts_in, int64_t now_in) {
  auto it = running_.find(attempt_id);
  if (it == running_.end()) return Status::Ok();
  Running& live = it->second;
  const bool first = !live.end.has_value();
  if (first) live.end = Running::End{state_in, reason_in, counts_in, now_in};
  const Running::End end = *live.end;
  if (end.state == jobs::kReportSucceeded) return CompleteAttempt(attempt_id, now_in);
  const std::string& state = end.state;
  const std::string& reason = end.reason;
  const bool counts = end.counts;
  const int64_t now = end.at_ms;
  AttemptRecord a = live.rec;
  a.state = state;
  a.message = reason;
  a.ended_ms = now;
  for (auto& rk : a.ranks) {
    if (rk.state == jobs::kReportRunning) rk.state = state == kAttemptLost ? "stopped" : state;
  }
  // Ranks still running elsewhere must stop: the attempt is over for everyone.
  for (const auto& rk : a.ranks) {
    const WorkerInfo* w = workers_.Find(rk.worker_id);
    if (first && rk.state != jobs::kReportSucceeded && w != nullptr && w->alive)
      SendCancel(rk.worker_id, a);
  }
  WLA3_ASSIGN_OR_RETURN(JobRecord job, store_->GetJob(a.job_id));
  WLA3_ASSIGN_OR_RETURN(auto stages, store_->GetStages(a.job_id));
  WLA3_CHECK_LT(size_t(a.stage_index), stages.size());
  StageRecord& st = stages[size_t(a.stage_index)];
  if (counts) st.attempts_used += 1;
  std::string event;
  if (IsTerminalJobState(job.state)) {
    // Cancelled (or otherwise ended) meanwhile: only record how the attempt ended.
    event = "attempt " + a.id + " ended (" + state + "): " + reason;
  } else if (st.attempts_used >= st.max_attempts && counts) {
    st.state = kJobFailed;
    st.message = reason;
    st.ended_ms = now;
    job.state = kJobFailed;
    job.message = "stage " + st.name + " failed after " + std::to_string(st.attempts_used) +
                  " of " + std::to_string(st.max_attempts) + " attempts: " + reason;
    job.ended_ms = now;
    event = job.message;
  } else {
    st.state = kStagePending;
    st.message = reason;
    event = "attempt " + a.id + " " + state + ": " + reason + "; rescheduling (" +
            std::to_string(st.attempts_used) + " of " + std::to_string(st.max_attempts) +
            " attempts used)";
  }
  job.updated_ms = now;
  WLA3_RETURN_IF_ERROR(
      CommitEnd(a, st, job, job.state == kJobFailed ? "job_failed" : "attempt_ended", event));
  WLA3_LOG(kWarning, kLog) << event;
  return Status::Ok();
}

Status Scheduler::CommitEnd(const AttemptRecord& a, const StageRecord& st, const JobRecord& job,
                            const char* event_kind, const std::string& event) {
  Status committed = store_->Transaction([&]() -> Status {
    WLA3_RETURN_IF_ERROR(store_->UpdateAttempt(a));
    WLA3_RETURN_IF_ERROR(store_->UpdateStage(st));
    WLA3_RETURN_IF_ERROR(store_->UpdateJob(job));
    return store_->AddEvent(a.job_id, event_kind, event, a.ended_ms);
  });
  if (!committed.ok()) {
    return committed.WithContext("recording that attempt " + a.id + " " + a.state +
                                 " (retried every tick)");
  }
  running_.erase(a.id);
  PublishJob(a.job_id);
  std::lock_guard<std::mutex> lock(tick_mu_);
  kick_ = true;
  tick_cv_.notify_all();
  return Status::Ok();
}

Status Scheduler::CompleteAttempt(const std::string& attempt_id, int64_t now_in) {
  auto it = running_.find(attempt_id);
  if (it == running_.end()) return Status::Ok();
  Running& live = it->second;
  if (!live.end) live.end = Running::End{jobs::kReportSucceeded, "", false, now_in};
  const int64_t now = live.end->at_ms;
  AttemptRecord a = live.rec;
  a.state = jobs::kReportSucceeded;
  a.ended_ms = now;
  // ordered_json keeps each stage's column order for the result table.
  nlohmann::ordered_json ranks = nlohmann::ordered_json::array();
  for (const auto& rk : a.ranks) {
    nlohmann::ordered_json row = nlohmann::ordered_json::parse(rk.result_json, nullptr, false);
    if (row.is_discarded()) row = nlohmann::ordered_json::object();
    if (!row.is_object()) row = {{"value", row}};
    nlohmann::ordered_json entry = {{"rank", rk.rank}, {"worker", rk.worker_id}};
    for (auto it = row.begin(); it != row.end(); ++it) entry[it.key()] = it.value();
    ranks.push_back(entry);
  }
  nlohmann::ordered_json stage_result = {{"attempt", a.id}, {"ranks", ranks}};
  WLA3_ASSIGN_OR_RETURN(JobRecord job, store_->GetJob(a.job_id));
  WLA3_ASSIGN_OR_RETURN(auto stages, store_->GetStages(a.job_id));
  StageRecord& st = stages[size_t(a.stage_index)];
  st.state = kJobSucceeded;
  st.result_json = stage_result.dump();
  st.message = "";
  st.ended_ms = now;
  if (st.total > 0) st.step = st.total;
  bool last = size_t(a.stage_index) + 1 == stages.size();
  std::string event = "stage " + st.name + " succeeded (attempt " + a.id + ")";
  if (!IsTerminalJobState(job.state) && last) {
    nlohmann::ordered_json result = {{"stages", nlohmann::ordered_json::array()}};
    for (const auto& s : stages) {
      nlohmann::ordered_json sr = nlohmann::ordered_json::parse(s.result_json, nullptr, false);
      if (sr.is_discarded()) sr = nullptr;
      result["stages"].push_back({{"name", s.name}, {"kind", s.kind}, {"result", sr}});
    }
    job.state = kJobSucceeded;
    job.result_json = result.dump();
    job.ended_ms = now;
    job.message = "all " + std::to_string(stages.size()) + " stages succeeded";
    event += "; job succeeded";
  }
  job.updated_ms = now;
  WLA3_RETURN_IF_ERROR(CommitEnd(a, st, job, last ? "job_succeeded" : "stage_succeeded", event));
  WLA3_LOG(kInfo, kLog) << event;
  return Status::Ok();
}

}  // namespace wla3::coordinator
