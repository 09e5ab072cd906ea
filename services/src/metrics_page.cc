#include "wla3/policy/metrics_page.h"

#include "wla3/http/prometheus.h"

namespace wla3::policy {

std::string RenderPolicyMetrics(const EngineSnapshot& snap, const std::string& service_id,
                                const PolicyMetadata& meta) {
  http::PrometheusText out;
  out.Family("wla3_policy_info", "gauge", "The policy this service serves (always 1).");
  out.Sample({{"service", service_id}, {"policy", meta.kind}, {"embodiment", meta.embodiment}}, 1);
  out.Family("wla3_policy_observations_total", "counter", "Observations received.");
  out.Sample({}, double(snap.observations));
  out.Family("wla3_policy_chunks_published_total", "counter", "Action chunks published.");
  out.Sample({}, double(snap.chunks_published));
  const auto by_reason = [&out](const char* name, const char* help,
                                const std::map<std::string, uint64_t>& counts) {
    out.Family(name, "counter", help);
    for (const auto& [reason, n] : counts) out.Sample({{"reason", reason}}, double(n));
  };
  by_reason("wla3_policy_observations_refused_total",
            "Observations not answered, by reason (bad input, or a new robot beyond --max-robots).",
            snap.observations_refused_by_reason);
  by_reason("wla3_policy_chunks_rejected_total",
            "Chunks the output checks refused to publish, by reason.",
            snap.chunks_rejected_by_reason);
  by_reason("wla3_policy_failures_total", "Inference or publishing failures, by reason.",
            snap.failures_by_reason);
  out.Family("wla3_policy_chunk_latency_ms", "histogram",
             "Observation received to chunk written, per published chunk, ms.");
  out.Histogram({}, snap.chunk_latency_ms);
  int64_t ok = 0, error = 0;
  for (const RobotStatus& r : snap.robots) (r.ok ? ok : error) += 1;
  out.Family("wla3_policy_robots", "gauge",
             "Robots the service knows, by state (error: its last observation or chunk failed).");
  out.Sample({{"state", "ok"}}, double(ok));
  out.Sample({{"state", "error"}}, double(error));
  return out.Take();
}

}  // namespace wla3::policy
