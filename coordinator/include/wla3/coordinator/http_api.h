// The coordinator's read-only HTTP face (wla3-coordinator --http HOST:PORT): a live
// dashboard page, a JSON API, and Prometheus /metrics.
//
//   GET /                          the dashboard (one self-contained page, no external assets)
//   GET /api/jobs[?limit=N&active=1]      jobs, newest first       (as `wla3 status --json`)
//   GET /api/jobs/ID                      one job, stages, attempts (as `wla3 status ID --json`)
//   GET /api/jobs/ID/metrics[?stage=I&limit=N]   metric history     (as `wla3 metrics --json`)
//   GET /api/jobs/ID/logs[?after=SEQ]     events after SEQ          (as `wla3 logs --json`)
//   GET /api/workers                      workers                   (as `wla3 workers --json`)
//   GET /metrics                          Prometheus text format 0.0.4
//
// Every JSON route is answered by Scheduler::HandleRequest, the same code that answers
// the CLI over DDS, so the two never disagree. Errors are JSON {"error": code,
// "message": why} with 400 (bad query), 404 (no such job or stage) or 500. Nothing here
// changes a job: submitting and cancelling stay on the authenticated DDS control plane.
#pragma once

#include <string>

#include "wla3/coordinator/scheduler.h"
#include "wla3/http/server.h"

namespace wla3::coordinator {

// Adds the routes above to `server`. `scheduler` must outlive the server's Stop().
void AddHttpRoutes(http::Server& server, Scheduler& scheduler);

// The /metrics page for one snapshot (public for tests).
std::string RenderPrometheus(const SchedulerMetrics& metrics);

// The dashboard page (coordinator/src/dashboard.html, compiled in).
const std::string& DashboardPage();

}  // namespace wla3::coordinator
