// The policy service over DDS: a PolicyEngine (engine.h) fed by the observation topic,
// publishing action chunks, per-chunk timing and the metadata/health topic.
//
//   rt/wla3/observations  (Observation_, best effort)      -> engine (listener thread copies)
//   rt/wla3/action_chunks (ActionChunk_, reliable)          <- inference thread
//     (and rt/NS/wla3/observations, rt/NS/wla3/action_chunks for each namespace NS served:
//     a chunk goes out in the namespace its observation came from)
//   rt/wla3/chunk_timing  (ChunkTiming_, best effort)       <- inference thread, per chunk
//   rt/wla3/policy_status (PolicyStatus_, reliable, transient-local, keep-last 1)
//                         <- at start, on every robot state change, every status_period_ms
//
// The DDS listener thread only copies the observation and queues it; inference, checks
// and every write happen on the thread that calls RunPolicyServer().
//
// Thread-safety: RunPolicyServer() blocks its caller until `stop` is set (polled at least
// every 50 ms); `stop` may be set from any thread or a signal handler.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/idl/robot_topics.h"
#include "wla3/policy/engine.h"
#include "wla3/policy/policy.h"

namespace wla3::dds {
class Participant;
}

namespace wla3::policy {

using idl::kActionChunkTopic;
using idl::kChunkTimingTopic;
using idl::kObservationTopic;
using idl::kPolicyStatusTopic;

struct ServerOptions {
  EngineOptions engine;
  // Unique name on the status topic. Default (empty): "wla3-policy-<host>-<pid>".
  std::string service_id;
  int64_t status_period_ms = 1000;  // REQUIRES: >= 10. Default: 1000
  // The ROS 2 namespaces whose robot topics are served (robot_topics.h; "" or "/": the
  // shared topics). REQUIRES: 1..64 valid namespaces, none named twice. Default: {""}
  std::vector<std::string> namespaces{""};
  // Stop after publishing this many chunks (0: until `stop`). For benchmarks and tests.
  int64_t max_chunks = 0;
  // Serve Prometheus /metrics (metrics_page.h) on this "HOST:PORT" (http/server.h
  // ParseAddress; port 0: any free one, named on the ready line). Empty: no endpoint.
  std::string metrics_listen;
  Status Validate() const;
};

struct ServerCounters {
  EngineSnapshot snapshot;
  int64_t status_published = 0;
};

// Opens the endpoints, prints "wla3-policy ready ..." to stdout (ending with "metrics
// http://HOST:PORT/metrics" when metrics_listen is set) and serves until `stop`.
// Errors: InvalidArgument (options), Unavailable (DDS entities, the metrics address).
Expected<ServerCounters> RunPolicyServer(dds::Participant& participant, Policy& policy,
                                         const ServerOptions& options,
                                         const std::atomic<bool>& stop);

}  // namespace wla3::policy
