#include "wla3/testing/process_cluster.h"

#include <algorithm>
#include <nlohmann/json.hpp>
#include <thread>

namespace wla3::testing {

ProcessCluster::ProcessCluster(Options options)
    : options_(std::move(options)), dir_("wla3-cluster"), domain_(UniqueDomain()) {}

ProcessCluster::~ProcessCluster() {
  // Workers first: a coordinator that outlives them reports them lost, not the reverse.
  for (auto& [name, w] : workers_) w.reset();
  coordinator_.reset();
}

std::map<std::string, std::string> ProcessCluster::Env() const {
  std::map<std::string, std::string> env = options_.env;
  env["WLA3_DOMAIN"] = std::to_string(domain_);
  env["WLA3_DDS_PROFILE"] = options_.profile;
  env["WLA3_LEASE_MS"] = std::to_string(options_.lease_ms);
  return env;
}

Status ProcessCluster::Start() {
  WLA3_RETURN_IF_ERROR(StartCoordinator());
  for (int i = 1; i <= options_.workers; ++i)
    WLA3_RETURN_IF_ERROR(StartWorker("w" + std::to_string(i)));
  if (!WaitForWorkers(options_.workers, "idle", Deadline::InMillis(20000)))
    return Status::Timeout("the coordinator did not list " + std::to_string(options_.workers) +
                           " idle workers within 20 s");
  return Status::Ok();
}

Status ProcessCluster::StartCoordinator() {
  if (coordinator_ && coordinator_->Running())
    return Status::FailedPrecondition("coordinator already running");
  if (coordinator_) old_logs_.push_back(coordinator_->Output());
  ProcessOptions p;
  p.program = BinPath("wla3-coordinator");
  p.args = {"--db", dir_.File("jobs.db"), "--artifacts", dir_.File("artifacts")};
  for (const auto& a : options_.coordinator_args) p.args.push_back(a);
  p.env = Env();
  for (const auto& [k, v] : options_.coordinator_env) p.env[k] = v;
  p.output_path = dir_.File("coordinator." + std::to_string(++coordinator_runs_) + ".log");
  WLA3_ASSIGN_OR_RETURN(coordinator_, ChildProcess::Spawn(p));
  if (!coordinator_->WaitForOutput("ready:", Deadline::InMillis(20000)))
    return Status::Unavailable("wla3-coordinator did not become ready:\n" + coordinator_->Output());
  return Status::Ok();
}

std::string ProcessCluster::CoordinatorHttpUrl() const {
  if (!coordinator_) return "";
  const std::string out = coordinator_->Output(), key = "dashboard on ";
  const size_t at = out.find(key);
  if (at == std::string::npos) return "";
  const size_t begin = at + key.size(), end = out.find('/', out.find("//", begin) + 2);
  return end == std::string::npos ? "" : out.substr(begin, end - begin);
}

Status ProcessCluster::StartWorker(const std::string& name, const std::vector<std::string>& extra,
                                   const std::map<std::string, std::string>& env) {
  auto& slot = workers_[name];
  if (slot) {
    if (slot->Running()) return Status::FailedPrecondition("worker " + name + " already running");
    old_logs_.push_back(slot->Output());
  }
  ProcessOptions p;
  p.program = BinPath("wla3-worker");
  p.args = {"--name", name};
  for (const auto& a : options_.worker_args) p.args.push_back(a);
  for (const auto& a : extra) p.args.push_back(a);
  p.env = Env();
  for (const auto& [k, v] : env) p.env[k] = v;
  // As deploy/cluster.sh does: each worker's compute core gets its share of the cores
  // (oversubscribed OpenMP threads wait at every op's barrier for a descheduled peer).
  if (!p.env.count("OMP_NUM_THREADS")) {
    const unsigned cores = std::max(1u, std::thread::hardware_concurrency());
    p.env["OMP_NUM_THREADS"] =
        std::to_string(std::max(1u, cores / static_cast<unsigned>(std::max(1, options_.workers))));
  }
  p.output_path = dir_.File("worker-" + name + ".log");
  WLA3_ASSIGN_OR_RETURN(slot, ChildProcess::Spawn(p));
  if (!slot->WaitForOutput("ready (", Deadline::InMillis(20000)))
    return Status::Unavailable("wla3-worker " + name + " did not become ready:\n" + slot->Output());
  return Status::Ok();
}

void ProcessCluster::KillCoordinator() {
  if (!coordinator_) return;
  coordinator_->Kill9();
  coordinator_->Wait(Deadline::InMillis(10000));
}

ChildProcess* ProcessCluster::worker(const std::string& name) {
  auto it = workers_.find(name);
  return it == workers_.end() ? nullptr : it->second.get();
}

RunResult ProcessCluster::Cli(const std::vector<std::string>& args, int64_t timeout_ms) {
  ProcessOptions p;
  p.program = BinPath("wla3");
  p.args = args;
  p.env = Env();
  auto r = RunProcess(p, Deadline::InMillis(timeout_ms));
  if (!r.ok()) return RunResult{-1, r.status().ToString(), 0};
  return *r;
}

std::string ProcessCluster::CliJson(const std::vector<std::string>& args, int* exit_code) {
  std::vector<std::string> a = {"--json"};
  a.insert(a.end(), args.begin(), args.end());
  ProcessOptions p;
  p.program = BinPath("wla3");
  p.args = a;
  p.env = Env();
  // On success the CLI writes nothing to stderr, so the combined output is the JSON.
  auto r = RunProcess(p, Deadline::InMillis(30000));
  if (exit_code) *exit_code = r.ok() ? r->exit_code : -1;
  return r.ok() ? r->output : "{}";
}

bool ProcessCluster::WaitForWorkers(int n, const std::string& state, Deadline deadline) {
  for (;;) {
    int rc = 0;
    auto j = nlohmann::json::parse(CliJson({"workers"}, &rc), nullptr, false);
    if (rc == 0 && j.is_object() && j.contains("workers")) {
      int count = 0;
      for (const auto& w : j["workers"])
        if (w.value("alive", false) && (state.empty() || w.value("state", "") == state)) ++count;
      if (count >= n) return true;
    }
    if (deadline.Expired()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
}

std::string ProcessCluster::Logs() const {
  std::string out;
  for (const auto& l : old_logs_) out += "--- earlier process ---\n" + l;
  if (coordinator_) out += "--- coordinator ---\n" + coordinator_->Output();
  for (const auto& [name, w] : workers_)
    if (w) out += "--- worker " + name + " ---\n" + w->Output();
  return out;
}

}  // namespace wla3::testing
