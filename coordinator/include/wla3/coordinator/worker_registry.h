// The worker registry: what the coordinator knows about each worker from its status
// messages and from liveliness (a worker whose lease ran out is lost).
//
// Not thread-safe: the scheduler owns one and guards it with its own mutex.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "wla3/jobs/control_messages.h"

namespace wla3::coordinator {

struct WorkerInfo {
  jobs::WorkerStatusMsg status;
  bool alive = false;
  int64_t first_seen_ms = 0;
  int64_t last_seen_ms = 0;
  int64_t lost_ms = 0;  // when it was last lost; 0 if never
};

class WorkerRegistry {
 public:
  // A status marks its worker alive. Returns true when the worker was not alive before
  // (joined or came back).
  bool Update(const jobs::WorkerStatusMsg& status, int64_t now_ms);
  // Returns true when the worker was alive before.
  bool MarkLost(const std::string& worker_id, int64_t now_ms);
  const WorkerInfo* Find(const std::string& worker_id) const;
  // Alive workers whose last status says idle, sorted by id.
  std::vector<std::string> IdleWorkers() const;
  // Every worker ever seen (alive or lost), sorted by id.
  std::vector<WorkerInfo> All() const;
  int AliveCount() const;

 private:
  std::map<std::string, WorkerInfo> workers_;
};

}  // namespace wla3::coordinator
