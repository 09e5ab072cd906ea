// The control-plane transport (transport.h) over DDS, with the types of
// idl/control.idl. Topics, types and QoS are listed in docs/topics.md:
//
//   wla3/control/worker_status   WorkerStatus   reliable, transient-local, keep-last 1
//                                                per worker, liveliness lease
//   wla3/control/assignment      Assignment     reliable, transient-local, keep-last 1
//                                                per worker
//   wla3/control/attempt_report  AttemptReport  reliable, transient-local, keep-last 1
//                                                per (attempt, rank)
//   wla3/control/job_state       JobState       reliable, transient-local, keep-last 1
//                                                per job
//   wla3/control/jobs/{request,reply}   ControlRequest/ControlReply  (request/reply)
//   wla3/control/echo/{request,reply}   EchoRequest/EchoReply        (doctor probe)
//
// Messages with a `version` other than kControlVersion are dropped on receipt.
#pragma once

#include <cstdint>
#include <memory>

#include "wla3/common/status.h"
#include "wla3/dds/participant.h"
#include "wla3/jobs/transport.h"

namespace wla3::jobs {

struct DdsTransportOptions {
  dds::ParticipantOptions participant;
  // Worker-status liveliness lease: a worker is lost this long after its process
  // dies. Coordinator and workers must use the same value. Unit: ms. Default: 3000.
  // REQUIRES: 200 <= liveliness_lease_ms <= 600000.
  int64_t liveliness_lease_ms = 3000;
  // Coordinator: control requests (submit, status, ...) handled per second from one
  // client participant, with twice that at once (dds::RpcLimits). Beyond it a client is
  // answered once a second with `unavailable` ("too many requests") and its other
  // requests are dropped, so that a client sending as fast as it can does not starve
  // the others. 0: unlimited. REQUIRES: >= 0. Default: 100.
  double max_requests_per_s = 100;

  Status Validate() const;
};

// Each creates its own DDS participant. Errors: InvalidArgument (options), NotFound
// (profile XML), Unavailable (Fast DDS refused an entity).
Expected<std::unique_ptr<CoordinatorTransport>> MakeDdsCoordinatorTransport(
    const DdsTransportOptions& options);
Expected<std::unique_ptr<WorkerTransport>> MakeDdsWorkerTransport(
    const DdsTransportOptions& options);
Expected<std::unique_ptr<ClientTransport>> MakeDdsClientTransport(
    const DdsTransportOptions& options);

}  // namespace wla3::jobs
