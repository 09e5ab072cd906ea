// The names of the control-plane and collective topics (docs/topics.md "Control plane"),
// written once for every program that speaks them: the control transport
// (core/jobs/dds_transport.cc), the collective DDS transport
// (core/collective/transport/dds) and the security documents that grant them by role
// (clients/cli, `wla3 security documents`). Their types are in control.idl and
// collective.idl beside this folder.
#pragma once

namespace wla3::idl {

inline constexpr char kWorkerStatusTopic[] = "wla3/control/worker_status";  // control.idl
inline constexpr char kAssignmentTopic[] = "wla3/control/assignment";       // control.idl
inline constexpr char kReportTopic[] = "wla3/control/attempt_report";       // control.idl
inline constexpr char kJobStateTopic[] = "wla3/control/job_state";          // control.idl
// Request/reply services: the topics "<service>/request" and "<service>/reply" (dds/rpc.h).
inline constexpr char kJobsService[] = "wla3/control/jobs";  // CLI <-> coordinator
inline constexpr char kEchoService[] = "wla3/control/echo";  // worker <-> coordinator
// Every topic of a training group's collective: "wla3c/<job>/<attempt>/...".
inline constexpr char kCollectiveTopicPrefix[] = "wla3c/";  // collective.idl

}  // namespace wla3::idl
