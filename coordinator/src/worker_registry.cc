#include "wla3/coordinator/worker_registry.h"

namespace wla3::coordinator {

bool WorkerRegistry::Update(const jobs::WorkerStatusMsg& status, int64_t now_ms) {
  WorkerInfo& w = workers_[status.worker_id];
  bool joined = !w.alive;
  if (w.first_seen_ms == 0) w.first_seen_ms = now_ms;
  w.status = status;
  w.alive = true;
  w.last_seen_ms = now_ms;
  return joined;
}

bool WorkerRegistry::MarkLost(const std::string& worker_id, int64_t now_ms) {
  auto it = workers_.find(worker_id);
  if (it == workers_.end() || !it->second.alive) return false;
  it->second.alive = false;
  it->second.lost_ms = now_ms;
  return true;
}

const WorkerInfo* WorkerRegistry::Find(const std::string& worker_id) const {
  auto it = workers_.find(worker_id);
  return it == workers_.end() ? nullptr : &it->second;
}

std::vector<std::string> WorkerRegistry::IdleWorkers() const {
  std::vector<std::string> out;
  for (const auto& [id, w] : workers_)
    if (w.alive && w.status.state == jobs::kWorkerIdle) out.push_back(id);
  return out;
}

std::vector<WorkerInfo> WorkerRegistry::All() const {
  std::vector<WorkerInfo> out;
  for (const auto& [id, w] : workers_) out.push_back(w);
  return out;
}

int WorkerRegistry::AliveCount() const {
  int n = 0;
  for (const auto& [id, w] : workers_) n += w.alive ? 1 : 0;
  return n;
}

}  // namespace wla3::coordinator
