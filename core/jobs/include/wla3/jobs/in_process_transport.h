// An in-process transport: coordinator, workers and clients as threads of one process,
// with the delivery semantics of the DDS transport (transport.h) and fault injection.
//
//   InProcessBus bus;
//   auto coord = bus.MakeCoordinatorTransport();
//   auto w = bus.MakeWorkerTransport();
//   ...
//   bus.KillWorker("w1");   // as if the process died: the coordinator hears it is lost
//
// Messages published by any endpoint are queued and delivered in order by one
// dispatcher thread; Call() and Echo() run the coordinator's handler on the caller's
// thread, where a DDS request runs on the server's own serving thread (dds/rpc.h).
#pragma once

#include <memory>
#include <string>

#include "wla3/jobs/transport.h"

namespace wla3::jobs {

class InProcessBus {
 public:
  InProcessBus();
  ~InProcessBus();  // the endpoints made from it must be destroyed first
  InProcessBus(const InProcessBus&) = delete;
  InProcessBus& operator=(const InProcessBus&) = delete;

  std::unique_ptr<CoordinatorTransport> MakeCoordinatorTransport();
  std::unique_ptr<WorkerTransport> MakeWorkerTransport();
  std::unique_ptr<ClientTransport> MakeClientTransport();

  // Simulates the death of the worker's process: its endpoint stops receiving, its
  // status and reports are forgotten, and the coordinator's on_worker_lost runs.
  void KillWorker(const std::string& worker_id);
  // Drops every message matching `drop` before delivery (network partition, loss).
  void SetDropFilter(std::function<bool(const std::string& topic)> drop);
  // Blocks until every queued message has been delivered (bounded by `deadline`).
  bool Flush(Deadline deadline);

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace wla3::jobs
