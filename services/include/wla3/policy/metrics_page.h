// The policy service's Prometheus /metrics page (wla3-policy --metrics HOST:PORT): what a
// robot fleet's monitoring scrapes. Counters since the service started:
//   wla3_policy_observations_total, wla3_policy_chunks_published_total
//   wla3_policy_observations_refused_total{reason}   bad input, too many robots
//   wla3_policy_chunks_rejected_total{reason}        the output checks (checks.h)
//   wla3_policy_failures_total{reason}               inference or publishing failed
// and the histogram wla3_policy_chunk_latency_ms (observation received to chunk written),
// the gauge wla3_policy_robots{state} and wla3_policy_info{service,policy,embodiment} 1.
#pragma once

#include <string>

#include "wla3/policy/engine.h"

namespace wla3::policy {

std::string RenderPolicyMetrics(const EngineSnapshot& snapshot, const std::string& service_id,
                                const PolicyMetadata& metadata);

}  // namespace wla3::policy
