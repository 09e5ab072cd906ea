// The coordinator's read-only HTTP face (wla3-coordinator --http HOST:PORT): a live
// dashboard page, a JSON API, and Prometheus /metrics.
//
//   GET /                          the dashboard (one self-contained page, no external assets)
//   GET /api/jobs[?limit=N&active=1]      jobs, newest first       (as `wla3 status --json`)
//   GET /api/jobs/ID                      one job, stages, attempts (as `wla3 status ID --json`)
//   GET /api/jobs/ID/metrics[?stage=I&limit=N]   metric history     (as `wla3 metrics --json`)
//   GET /api/jobs/ID/logs[?after=SEQ]     events after SEQ          (as `wla3 logs --json`)
//   GET /api/jobs/ID/files[?under=P]      artifact files            (as `wla3 artifacts --json`)
//   GET /api/jobs/ID/files/PATH           one artifact file's bytes, typed by extension
//                                         (video/mp4, image/png, ...; at most 64 MiB)
//   GET /api/workers                      workers                   (as `wla3 workers --json`)
//   GET /metrics                          Prometheus text format 0.0.4
//
// Every JSON route is answered by Scheduler::HandleRequest, the same code that answers
// the CLI over DDS, so the two never disagree. Errors are JSON {"error": code,
// "message": why} with 400 (bad query or path), 404 (no such job, stage or file), 413
// (a file too large for the route) or 500. Artifact paths follow artifact_files.h: inside
// the job's folder, never through a link out of it. Nothing here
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
