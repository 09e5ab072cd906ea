#include "wla3/testing/in_process_cluster.h"

#include <thread>

#include <nlohmann/json.hpp>

namespace wla3::testing {

InProcessCluster::InProcessCluster(Options options)
    : options_(std::move(options)), client_(bus_.MakeClientTransport()) {}

InProcessCluster::~InProcessCluster() {
  for (auto& [name, slot] : workers_) slot.worker.reset();
  workers_.clear();
  StopCoordinator();
  client_.reset();
}

Status InProcessCluster::StartCoordinator() {
  if (scheduler_) return Status::FailedPrecondition("coordinator already running");
  WLA3_ASSIGN_OR_RETURN(store_, coordinator::JobStore::Open(options_.db_path));
  coord_transport_ = bus_.MakeCoordinatorTransport();
  coordinator::SchedulerOptions so;
  so.artifact_dir = options_.artifact_dir;
  so.adopt_grace_ms = options_.adopt_grace_ms;
  so.max_unfinished_jobs = options_.max_unfinished_jobs;
  so.tick_ms = options_.tick_ms;
  so.progress_persist_ms = 0;
  scheduler_ = std::make_unique<coordinator::Scheduler>(so, store_.get(), coord_transport_.get());
  return scheduler_->Start();
}

void InProcessCluster::StopCoordinator() {
  if (scheduler_) scheduler_->Stop();
  scheduler_.reset();
  coord_transport_.reset();
  store_.reset();
}

Status InProcessCluster::AddWorker(const std::string& name, const stages::StageRegistry* registry) {
  if (workers_.count(name)) return Status::AlreadyExists("worker " + name);
  WorkerSlot slot;
  slot.transport = bus_.MakeWorkerTransport();
  worker::WorkerOptions wo;
  wo.worker_id = name;
  wo.progress_interval_ms = 0;
  slot.worker = std::make_unique<worker::Worker>(wo, slot.transport.get(),
                                                 registry ? registry : options_.registry);
  WLA3_RETURN_IF_ERROR(slot.worker->Start());
  workers_[name] = std::move(slot);
  return Status::Ok();
}

void InProcessCluster::KillWorker(const std::string& name) {
  auto it = workers_.find(name);
  if (it == workers_.end()) return;
  bus_.KillWorker(name);
  it->second.worker.reset();
  workers_.erase(it);
}

worker::Worker* InProcessCluster::GetWorker(const std::string& name) {
  auto it = workers_.find(name);
  return it == workers_.end() ? nullptr : it->second.worker.get();
}

Expected<jobs::ControlReplyMsg> InProcessCluster::Call(const std::string& op,
                                                       const std::string& job_id,
                                                       const std::string& spec_text,
                                                       const std::string& args_json) {
  jobs::ControlRequestMsg r;
  r.request_id = "t";
  r.client_id = "test";
  r.op = op;
  r.job_id = job_id;
  r.spec_name = "test.yaml";
  r.spec_text = spec_text;
  r.args_json = args_json;
  return client_->Call(r, Deadline::InMillis(5000));
}

Expected<std::string> InProcessCluster::Submit(const std::string& yaml) {
  WLA3_ASSIGN_OR_RETURN(auto reply, Call(jobs::kOpSubmit, "", yaml));
  if (reply.code != "ok") return Status::InvalidArgument(reply.message);
  auto body = nlohmann::json::parse(reply.body_json, nullptr, false);
  if (!body.is_object() || !body.contains("job_id"))
    return Status::Internal("no job_id in " + reply.body_json);
  return body["job_id"].get<std::string>();
}

std::string InProcessCluster::JobState(const std::string& job_id) {
  auto reply = Call(jobs::kOpStatus, job_id);
  if (!reply.ok() || reply->code != "ok") return "";
  auto body = nlohmann::json::parse(reply->body_json, nullptr, false);
  return body.is_object() ? body.value("state", "") : "";
}

bool InProcessCluster::WaitForJobState(const std::string& job_id, const std::string& state,
                                       Deadline deadline) {
  for (;;) {
    if (JobState(job_id) == state) return true;
    if (deadline.Expired()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

bool InProcessCluster::WaitForIdleWorkers(int n, Deadline deadline) {
  for (;;) {
    auto reply = Call(jobs::kOpWorkers);
    if (reply.ok() && reply->code == "ok") {
      auto body = nlohmann::json::parse(reply->body_json, nullptr, false);
      int idle = 0;
      if (body.is_object() && body.contains("workers"))
        for (const auto& w : body["workers"])
          idle += w.value("alive", false) && w.value("state", "") == "idle" ? 1 : 0;
      if (idle >= n) return true;
    }
    if (deadline.Expired()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

}  // namespace wla3::testing
