// The scheduler's request front: the control requests (submit, cancel, status, list,
// logs, metrics, workers, files, fetch) and their JSON replies, the metrics snapshot and
// the artifact paths of the HTTP API (scheduler.h). The attempt state machine is in
// scheduler.cc.
#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "scheduler_views.h"
#include "wla3/common/clock.h"
#include "wla3/common/log.h"
#include "wla3/coordinator/artifact_files.h"
#include "wla3/coordinator/scheduler.h"
#include "wla3/jobs/artifact_transfer.h"
#include "wla3/jobs/job_spec.h"

namespace wla3::coordinator {

using views::AttemptJson;
using views::JobJson;
using views::json;
using views::kLog;
using views::kOps;
using views::LiveProgress;
using views::ParseOr;
using views::Reply;
using views::StageJson;
using views::ValidId;

jobs::ControlReplyMsg Scheduler::HandleRequest(const jobs::ControlRequestMsg& r) {
  jobs::ControlReplyMsg reply = Answer(r);
  const bool known = std::find(std::begin(kOps), std::end(kOps), r.op) != std::end(kOps);
  std::lock_guard<std::mutex> lock(requests_mu_);
  ++request_counts_[{known ? r.op : "other", reply.code}];
  return reply;
}

jobs::ControlReplyMsg Scheduler::Answer(const jobs::ControlRequestMsg& r) {
  if (r.version != jobs::kControlVersion)
    return Reply(r, Status::FailedPrecondition("request version " + std::to_string(r.version) +
                                               " is not the coordinator's " +
                                               std::to_string(jobs::kControlVersion) +
                                               "; use a matching wla3 CLI"));
  if (r.request_id.size() > 256 || r.client_id.size() > 256 || r.op.size() > 64 ||
      r.job_id.size() > 256 || r.spec_name.size() > 4096 || r.args_json.size() > 65536 ||
      r.spec_text.size() > options_.max_request_bytes)
    return Reply(r,
                 Status::InvalidArgument("request field too long (limits: ids 256 bytes, "
                                         "spec " +
                                         std::to_string(options_.max_request_bytes) + " bytes)"));
  try {
    if (r.op == jobs::kOpSubmit) return Submit(r);
    if (r.op == jobs::kOpCancel) return Cancel(r);
    if (r.op == jobs::kOpStatus) return StatusOf(r);
    if (r.op == jobs::kOpList) return List(r);
    if (r.op == jobs::kOpLogs) return Logs(r);
    if (r.op == jobs::kOpWorkers) return Workers(r);
    if (r.op == jobs::kOpMetrics) return Metrics(r);
    if (r.op == jobs::kOpFiles) return Files(r);
    if (r.op == jobs::kOpFetch) return Fetch(r);
  } catch (const std::exception& e) {
    // JSON of odd content (invalid UTF-8 in a stored string) must not take us down.
    return Reply(r, Status::Internal(std::string("request failed: ") + e.what()));
  }
  std::string known;
  for (const char* op : kOps) known += (known.empty() ? "" : ", ") + std::string(op);
  return Reply(
      r, Status::InvalidArgument("unknown op '" + r.op.substr(0, 64) + "' (known: " + known + ")"));
}

jobs::ControlReplyMsg Scheduler::Submit(const jobs::ControlRequestMsg& r) {
  std::string name = r.spec_name.empty() ? "<submitted spec>" : r.spec_name;
  auto spec = jobs::ParseJobSpec(r.spec_text, name, &options_.paths);
  if (!spec.ok()) return Reply(r, spec.status());
  std::lock_guard<std::mutex> lock(mu_);
  // A client that retries a submit after a timeout sends the same submit_key, so the
  // job is created once.
  std::string key;
  json args = ParseOr(r.args_json, json::object());
  if (args.is_object() && args.contains("submit_key") && args["submit_key"].is_string()) {
    key = args["submit_key"].get<std::string>();
    if (key.size() > 128)
      return Reply(r, Status::InvalidArgument("submit_key longer than 128 bytes"));
  }
  auto counts = store_->CountJobsByState();
  if (!counts.ok()) return Reply(r, counts.status());
  int64_t unfinished = 0;
  for (const auto& [state, n] : *counts)
    if (!IsTerminalJobState(state)) unfinished += n;
  if (unfinished >= options_.max_unfinished_jobs)
    return Reply(r, Status::FailedPrecondition(
                        "the coordinator already holds " + std::to_string(unfinished) +
                        " unfinished jobs, its limit (wla3-coordinator --max-unfinished-jobs " +
                        std::to_string(options_.max_unfinished_jobs) +
                        "); wait for some to finish or cancel some"));
  auto job = store_->CreateJob(*spec, name, r.spec_text, key, WallMillis());
  if (!job.ok()) return Reply(r, job.status());
  WLA3_LOG(kInfo, kLog) << "job " << job->id << " (" << job->name << ") submitted";
  PublishJob(job->id);
  {
    std::lock_guard<std::mutex> tl(tick_mu_);
    kick_ = true;
    tick_cv_.notify_all();
  }
  return Reply(r, Status::Ok(), {{"job_id", job->id}, {"name", job->name}});
}

jobs::ControlReplyMsg Scheduler::Cancel(const jobs::ControlRequestMsg& r) {
  std::lock_guard<std::mutex> lock(mu_);
  auto job = store_->GetJob(r.job_id);
  if (!job.ok()) return Reply(r, job.status());
  if (IsTerminalJobState(job->state))
    return Reply(r, Status::FailedPrecondition("job " + job->id + " has already " +
                                               (job->state == kJobSucceeded ? "succeeded"
                                                : job->state == kJobFailed  ? "failed"
                                                                            : "been cancelled")));
  int64_t now = WallMillis();
  JobRecord j = *job;
  j.state = kJobCancelled;
  j.message = "cancelled by " + (r.client_id.empty() ? std::string("a client") : r.client_id);
  j.ended_ms = now;
  j.updated_ms = now;
  auto stages = store_->GetStages(j.id);
  if (!stages.ok()) return Reply(r, stages.status());
  std::vector<std::string> attempts;
  for (const auto& [id, run] : running_)
    if (run.rec.job_id == j.id) attempts.push_back(id);
  Status s = store_->Transaction([&]() -> Status {
    for (auto& st : *stages) {
      if (st.state == kStagePending || st.state == kJobRunning) {
        st.state = kJobCancelled;
        st.ended_ms = now;
        WLA3_RETURN_IF_ERROR(store_->UpdateStage(st));
      }
    }
    WLA3_RETURN_IF_ERROR(store_->UpdateJob(j));
    return store_->AddEvent(j.id, "cancelled", j.message, now);
  });
  if (!s.ok()) return Reply(r, s);
  for (const auto& id : attempts) {
    Status e = EndAttempt(id, jobs::kReportCancelled, "job cancelled", false, now);
    if (!e.ok()) {
      WLA3_LOG(kError, kLog) << e.ToString();
    }
  }
  PublishJob(j.id);
  return Reply(r, Status::Ok(), {{"job_id", j.id}, {"state", j.state}});
}

jobs::ControlReplyMsg Scheduler::StatusOf(const jobs::ControlRequestMsg& r) {
  if (r.job_id.empty()) return List(r);
  std::lock_guard<std::mutex> lock(mu_);
  auto job = store_->GetJob(r.job_id);
  if (!job.ok()) return Reply(r, job.status());
  auto stages = store_->GetStages(r.job_id);
  auto attempts = store_->AttemptsOf(r.job_id);
  auto artifacts = store_->ArtifactsOf(r.job_id);
  if (!stages.ok()) return Reply(r, stages.status());
  if (!attempts.ok()) return Reply(r, attempts.status());
  if (!artifacts.ok()) return Reply(r, artifacts.status());
  json body = JobJson(*job);
  body["stages"] = json::array();
  for (auto& s : *stages) {
    json sj = StageJson(s);
    for (const auto& [id, run] : running_) {
      if (run.rec.job_id == s.job_id && run.rec.stage_index == s.index && !run.rec.ranks.empty()) {
        const RankRecord& r0 = run.rec.ranks.front();
        const auto [step, total] = LiveProgress(run.rec.ranks, run.shares_work);
        sj["step"] = step;
        sj["total"] = total;
        sj["rate"] = run.rate.rate();
        sj["metrics"] = ParseOr(r0.metrics_json, json::object());
      }
    }
    body["stages"].push_back(sj);
  }
  body["attempts"] = json::array();
  for (auto& a : *attempts) {
    auto live = running_.find(a.id);
    body["attempts"].push_back(AttemptJson(live != running_.end() ? live->second.rec : a));
  }
  body["artifacts"] = json::array();
  for (auto& a : *artifacts)
    body["artifacts"].push_back({{"stage_index", a.stage_index},
                                 {"attempt", a.attempt_id},
                                 {"kind", a.kind},
                                 {"path", a.path},
                                 {"sha256", a.sha256},
                                 {"size", a.size},
                                 {"producer", a.producer}});
  return Reply(r, Status::Ok(), body);
}

jobs::ControlReplyMsg Scheduler::List(const jobs::ControlRequestMsg& r) {
  json args = ParseOr(r.args_json, json::object());
  int limit = 50;
  bool active = false;
  if (args.is_object()) {
    if (args.contains("limit") && args["limit"].is_number_integer())
      limit = std::clamp(args["limit"].get<int>(), 0, 10000);
    if (args.contains("active") && args["active"].is_boolean()) active = args["active"].get<bool>();
  }
  std::lock_guard<std::mutex> lock(mu_);
  auto jobs = store_->ListJobs(limit, active);
  if (!jobs.ok()) return Reply(r, jobs.status());
  json body = json::array();
  for (const auto& j : *jobs) {
    json jj = JobJson(j);
    jj.erase("result");
    auto stages = store_->GetStages(j.id);
    if (stages.ok()) {
      int done = 0;
      std::string current;
      for (const auto& s : *stages) {
        if (s.state == kJobSucceeded) {
          ++done;
        } else if (current.empty()) {
          current = s.name;
        }
      }
      jj["stages_done"] = done;
      jj["stage_count"] = stages->size();
      jj["current_stage"] = current;
    }
    body.push_back(jj);
  }
  return Reply(r, Status::Ok(), {{"jobs", body}});
}

jobs::ControlReplyMsg Scheduler::Logs(const jobs::ControlRequestMsg& r) {
  json args = ParseOr(r.args_json, json::object());
  int64_t after = 0;
  if (args.is_object() && args.contains("after") && args["after"].is_number_integer())
    after = args["after"].get<int64_t>();
  std::lock_guard<std::mutex> lock(mu_);
  auto job = store_->GetJob(r.job_id);
  if (!job.ok()) return Reply(r, job.status());
  auto events = store_->EventsOf(r.job_id, after, 10000);
  if (!events.ok()) return Reply(r, events.status());
  json body = json::array();
  for (const auto& e : *events)
    body.push_back(
        {{"seq", e.seq}, {"time_ms", e.time_ms}, {"kind", e.kind}, {"message", e.message}});
  return Reply(r, Status::Ok(), {{"job_id", r.job_id}, {"state", job->state}, {"events", body}});
}

jobs::ControlReplyMsg Scheduler::Metrics(const jobs::ControlRequestMsg& r) {
  // args: {"stage": index (optional; all stages), "limit": rows per stage (optional)}.
  const json args = ParseOr(r.args_json, json::object());
  int stage = -1;
  size_t limit = 1000;
  if (args.is_object() && args.contains("stage")) {
    if (!args["stage"].is_number_integer() || args["stage"].get<int64_t>() < 0)
      return Reply(r, Status::InvalidArgument("metrics: 'stage' must be a stage index >= 0"));
    stage = int(std::min<int64_t>(args["stage"].get<int64_t>(), 1 << 20));
  }
  if (args.is_object() && args.contains("limit")) {
    if (!args["limit"].is_number_integer() || args["limit"].get<int64_t>() < 2 ||
        args["limit"].get<int64_t>() > 100000)
      return Reply(r, Status::InvalidArgument("metrics: 'limit' must be within 2..100000"));
    limit = size_t(args["limit"].get<int64_t>());
  }
  std::lock_guard<std::mutex> lock(mu_);
  auto job = store_->GetJob(r.job_id);
  if (!job.ok()) return Reply(r, job.status());
  auto stages = store_->GetStages(r.job_id);
  if (!stages.ok()) return Reply(r, stages.status());
  if (stage >= int(stages->size()))
    return Reply(r, Status::NotFound(r.job_id + " has no stage " + std::to_string(stage) +
                                     " (it has " + std::to_string(stages->size()) + ")"));
  auto rows = store_->MetricsOf(r.job_id, stage);
  if (!rows.ok()) return Reply(r, rows.status());
  json out = json::array();
  for (const StageRecord& st : *stages) {
    if (stage >= 0 && st.index != stage) continue;
    std::vector<const MetricRow*> mine;
    for (const MetricRow& m : *rows)
      if (m.stage_index == st.index) mine.push_back(&m);
    // Evenly thinned to `limit`, the first and the last row kept.
    json list = json::array();
    const size_t n = mine.size(), keep = std::min(n, limit);
    for (size_t i = 0; i < keep; ++i) {
      const MetricRow& m = *mine[keep == 1 ? n - 1 : i * (n - 1) / (keep - 1)];
      list.push_back({{"step", m.step},
                      {"time_ms", m.time_ms},
                      {"metrics", ParseOr(m.metrics_json, json::object())}});
    }
    out.push_back({{"index", st.index},
                   {"name", st.name},
                   {"kind", st.kind},
                   {"state", st.state},
                   {"unit", st.unit},
                   {"rows_kept", n},
                   {"rows", list}});
  }
  return Reply(r, Status::Ok(), {{"job_id", r.job_id}, {"stages", out}});
}

jobs::ControlReplyMsg Scheduler::Workers(const jobs::ControlRequestMsg& r) {
  std::lock_guard<std::mutex> lock(mu_);
  json body = json::array();
  for (const auto& w : workers_.All()) {
    body.push_back({{"id", w.status.worker_id},
                    {"host", w.status.host},
                    {"cores", w.status.cores},
                    {"pid", w.status.pid},
                    {"alive", w.alive},
                    {"state", w.alive ? w.status.state : std::string("lost")},
                    {"job_id", w.status.job_id},
                    {"attempt_id", w.status.attempt_id},
                    {"rank", w.status.rank},
                    {"last_seen_ms", w.last_seen_ms}});
  }
  return Reply(r, Status::Ok(), {{"workers", body}});
}

Expected<SchedulerMetrics> Scheduler::MetricsSnapshot() {
  SchedulerMetrics m;
  for (const char* state : {kJobQueued, kJobRunning, kJobSucceeded, kJobFailed, kJobCancelled})
    m.jobs_by_state[state] = 0;
  for (const char* state : {jobs::kWorkerIdle, jobs::kWorkerBusy, jobs::kWorkerDraining, "lost"})
    m.workers_by_state[state] = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    WLA3_ASSIGN_OR_RETURN(auto counts, store_->CountJobsByState());
    for (const auto& [state, n] : counts) m.jobs_by_state[state] = n;
    for (const WorkerInfo& w : workers_.All())
      ++m.workers_by_state[w.alive ? w.status.state : std::string("lost")];
    std::map<std::string, std::string> names;  // job id -> name
    for (const auto& [id, run] : running_) {
      SchedulerMetrics::Stage st;
      st.job_id = run.rec.job_id;
      st.stage_index = run.rec.stage_index;
      st.world = int(run.rec.ranks.size());
      std::tie(st.step, st.total) = LiveProgress(run.rec.ranks, run.shares_work);
      st.rate = run.rate.rate();
      if (!run.rec.ranks.empty()) st.metrics_json = run.rec.ranks.front().metrics_json;
      if (!names.count(st.job_id)) {
        auto job = store_->GetJob(st.job_id);
        names[st.job_id] = job.ok() ? job->name : "";
      }
      st.job_name = names[st.job_id];
      auto stages = store_->GetStages(st.job_id);
      if (stages.ok())
        for (const StageRecord& s : *stages)
          if (s.index == st.stage_index) st.stage_name = s.name, st.unit = s.unit;
      m.running.push_back(std::move(st));
    }
  }
  std::lock_guard<std::mutex> lock(requests_mu_);
  m.requests = request_counts_;
  return m;
}

Expected<std::string> Scheduler::JobDir(const std::string& job_id) {
  std::lock_guard<std::mutex> lock(mu_);
  WLA3_ASSIGN_OR_RETURN(const JobRecord job, store_->GetJob(job_id));
  return (std::filesystem::path(options_.artifact_dir) / job.id).string();
}

Expected<std::string> Scheduler::ArtifactFilePath(const std::string& job_id,
                                                  const std::string& relative) {
  WLA3_ASSIGN_OR_RETURN(const std::string dir, JobDir(job_id));
  return ResolveArtifactFile(dir, relative);
}

jobs::ControlReplyMsg Scheduler::Files(const jobs::ControlRequestMsg& r) {
  const json args = ParseOr(r.args_json, json::object());
  std::string under;
  if (args.is_object() && args.contains("under")) {
    if (!args["under"].is_string())
      return Reply(r, Status::InvalidArgument("files: 'under' must be a string"));
    under = args["under"].get<std::string>();
  }
  auto dir = JobDir(r.job_id);
  if (!dir.ok()) return Reply(r, dir.status());
  auto listing = ListArtifactFiles(*dir, under, jobs::kFilesMaxEntries);
  if (!listing.ok()) return Reply(r, listing.status());
  json files = json::array();
  for (const ArtifactFile& f : listing->files)
    files.push_back({{"path", f.path}, {"size", f.size}, {"mtime_ms", f.mtime_ms}});
  return Reply(r, Status::Ok(), {{"files", files}, {"truncated", listing->truncated}});
}

jobs::ControlReplyMsg Scheduler::Fetch(const jobs::ControlRequestMsg& r) {
  const json args = ParseOr(r.args_json, json::object());
  if (!args.is_object() || !args.contains("path") || !args["path"].is_string())
    return Reply(r, Status::InvalidArgument("fetch: args need 'path', a string"));
  int64_t offset = 0, length = jobs::kFetchMaxBytes;
  for (const auto& [key, value] : {std::pair<const char*, int64_t*>{"offset", &offset},
                                   std::pair<const char*, int64_t*>{"length", &length}}) {
    if (!args.contains(key)) continue;
    if (!args[key].is_number_integer())
      return Reply(
          r, Status::InvalidArgument(std::string("fetch: '") + key + "' must be a whole number"));
    *value = args[key].get<int64_t>();
  }
  if (length < 1 || length > jobs::kFetchMaxBytes)
    return Reply(r, Status::InvalidArgument("fetch: 'length' must be within 1.." +
                                            std::to_string(jobs::kFetchMaxBytes)));
  const std::string path = args["path"].get<std::string>();
  auto dir = JobDir(r.job_id);
  if (!dir.ok()) return Reply(r, dir.status());
  auto chunk = ReadArtifactChunk(*dir, path, offset, length);
  if (!chunk.ok()) return Reply(r, chunk.status());
  return Reply(r, Status::Ok(),
               {{"path", path},
                {"size", chunk->size},
                {"offset", chunk->offset},
                {"data", jobs::Base64Encode(chunk->bytes)}});
}

}  // namespace wla3::coordinator
