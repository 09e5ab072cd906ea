// The narrow transport the control plane runs on (DESIGN.md §2).
//
// Coordinator, worker and CLI logic talk only through these three interfaces. Two
// implementations exist: InProcessBus (in_process_transport.h), which runs everything
// as threads in one process for unit tests, and the DDS one (dds_transport.h) used by
// the binaries and the multi-process tests.
//
// Delivery semantics both implementations keep:
//  - worker status, assignments, attempt reports and job states are "latest value per
//    key" (transient-local keep-last-1): an endpoint that starts late receives the
//    current value of every live key;
//  - a worker whose process dies is reported to the coordinator by on_worker_lost
//    (DDS: the liveliness lease runs out), and its status/reports vanish with it;
//  - requests (Call, Echo) are answered synchronously with a bounded wait.
//
// Thread-safety: every method may be called from any thread. Handlers run on transport
// threads, possibly concurrently with each other; they must be thread-safe, should
// return quickly, and must not call Stop() of their own endpoint.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "wla3/common/clock.h"
#include "wla3/common/status.h"
#include "wla3/jobs/control_messages.h"

namespace wla3::jobs {

class CoordinatorTransport {
 public:
  struct Handlers {
    std::function<void(const WorkerStatusMsg&)> on_worker_status;
    std::function<void(const std::string& worker_id)> on_worker_lost;
    std::function<void(const AttemptReportMsg&)> on_report;
    std::function<ControlReplyMsg(const ControlRequestMsg&)> on_request;
    std::function<EchoReplyMsg(const EchoRequestMsg&)> on_echo;
  };
  virtual ~CoordinatorTransport() = default;
  // Starts delivering to `handlers` (all must be set). Called once.
  virtual Status Start(Handlers handlers) = 0;
  virtual Status PublishJobState(const JobStateMsg& state) = 0;
  // Delivered to the worker named by assignment.worker_id only.
  virtual Status SendAssignment(const AssignmentMsg& assignment) = 0;
  // Stops delivery; returns after every running handler has returned. Idempotent.
  virtual void Stop() = 0;
};

class WorkerTransport {
 public:
  struct Handlers {
    // Assignments addressed to this worker (run or cancel).
    std::function<void(const AssignmentMsg&)> on_assignment;
  };
  virtual ~WorkerTransport() = default;
  virtual Status Start(const std::string& worker_id, Handlers handlers) = 0;
  virtual Status PublishStatus(const WorkerStatusMsg& status) = 0;
  virtual Status PublishReport(const AttemptReportMsg& report) = 0;
  // Round trip to the coordinator. Errors: Unavailable (no coordinator), Timeout.
  virtual Expected<EchoReplyMsg> Echo(const EchoRequestMsg& request, Deadline deadline) = 0;
  virtual void Stop() = 0;
};

class ClientTransport {
 public:
  virtual ~ClientTransport() = default;
  // Errors: Unavailable ("no coordinator reachable ..."), Timeout.
  virtual Expected<ControlReplyMsg> Call(const ControlRequestMsg& request, Deadline deadline) = 0;
  // Every job state (the current one of every job first, then updates). A later call
  // replaces the subscription, but a delivery to the earlier callback may still be under
  // way: a callback must own (or outlive) what it touches.
  virtual Status SubscribeJobStates(std::function<void(const JobStateMsg&)> on_state) = 0;
  // Worker statuses as they change (current ones first). Called at most once.
  virtual Status SubscribeWorkerStatus(std::function<void(const WorkerStatusMsg&)> on_status) = 0;
};

}  // namespace wla3::jobs
