// wla3-coordinator: the job store, scheduler and worker registry behind DDS.
//
//   wla3-coordinator --db jobs.db --artifacts /shared/wla3 [--domain N] [--profile local]
//                    [--http 127.0.0.1:8080]   dashboard, JSON API and /metrics (http_api.h)
//
// SIGINT/SIGTERM stop it cleanly; kill -9 loses nothing acknowledged (the store is
// SQLite in WAL mode), and a restart on the same --db carries on where it stopped.
#include <condition_variable>
#include <csignal>
#include <iostream>
#include <mutex>
#include <optional>

#include <CLI/CLI.hpp>

#include "wla3/common/command_line.h"
#include "wla3/common/log.h"
#include "wla3/coordinator/http_api.h"
#include "wla3/coordinator/job_store.h"
#include "wla3/coordinator/scheduler.h"
#include "wla3/jobs/process_flags.h"

namespace {
std::mutex g_mu;
std::condition_variable g_cv;
volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  using namespace wla3;
  CLI::App app{"wla3-coordinator: schedules wla3 jobs onto workers over DDS"};
  jobs::ProcessFlags flags;
  flags.Add(app, "wla3-coordinator");
  std::string db;
  coordinator::SchedulerOptions opts;
  app.add_option("--db", db, "SQLite job store (created if missing)")->required();
  app.add_option("--artifacts", opts.artifact_dir, "artifact folder reachable by every worker")
      ->required();
  app.add_option("--data-root", opts.paths.data_roots,
                 "a folder whose files job specs may name by absolute path (repeatable); "
                 "relative paths name the job's own artifacts");
  app.add_option("--adopt-grace-ms", opts.adopt_grace_ms,
                 "after a restart, how long running attempts wait for their workers")
      ->capture_default_str();
  app.add_option("--max-events-per-job", opts.max_events_per_job,
                 "events kept per job: its first and the newest")
      ->capture_default_str();
  app.add_option("--max-unfinished-jobs", opts.max_unfinished_jobs,
                 "most queued or running jobs at once; a submit beyond it is refused")
      ->capture_default_str();
  double max_requests_per_s = jobs::DdsTransportOptions{}.max_requests_per_s;
  app.add_option("--max-requests-per-s", max_requests_per_s,
                 "control requests handled per second from one client (twice that at once); "
                 "0: unlimited")
      ->capture_default_str();
  std::string http_listen;
  app.add_option("--http", http_listen,
                 "serve the dashboard, the JSON API and Prometheus /metrics on HOST:PORT "
                 "(read-only; ':PORT' binds 127.0.0.1, port 0 picks a free one)");
  app.footer(Examples({"wla3-coordinator --db jobs.db --artifacts /shared/wla3",
                       "wla3-coordinator --db jobs.db --artifacts /shared/wla3 --domain 42 "
                       "--http :8080"}));
  if (auto rc = ParseCommandLine(app, argc, argv)) return *rc;

  auto dds_opts = flags.Resolve();
  if (!dds_opts.ok()) {
    std::cerr << "wla3-coordinator: " << dds_opts.status().ToString() << "\n";
    return 2;
  }
  dds_opts->max_requests_per_s = max_requests_per_s;
  // A restarted coordinator must wait longer than a worker's lease before declaring
  // an unclaimed attempt lost, or it would reschedule attempts whose workers live.
  if (app.count("--adopt-grace-ms") == 0) opts.adopt_grace_ms = 2 * dds_opts->liveliness_lease_ms;
  if (Status s = opts.Validate(); !s.ok()) {
    std::cerr << "wla3-coordinator: " << s.ToString() << "\n";
    return 2;
  }
  std::optional<http::Address> http_address;
  if (!http_listen.empty()) {
    auto parsed = http::ParseAddress(http_listen);
    if (!parsed.ok()) {
      std::cerr << "wla3-coordinator: --http: " << parsed.status().message() << "\n";
      return 2;
    }
    http_address = *parsed;
  }
  auto store = coordinator::JobStore::Open(db);
  if (!store.ok()) {
    std::cerr << "wla3-coordinator: " << store.status().ToString() << "\n";
    return 1;
  }
  auto transport = jobs::MakeDdsCoordinatorTransport(*dds_opts);
  if (!transport.ok()) {
    std::cerr << "wla3-coordinator: " << transport.status().ToString() << "\n";
    return 1;
  }
  coordinator::Scheduler scheduler(opts, store->get(), transport->get());
  if (Status s = scheduler.Start(); !s.ok()) {
    std::cerr << "wla3-coordinator: " << s.ToString() << "\n";
    return 1;
  }
  http::Server http_server;
  if (http_address) {
    coordinator::AddHttpRoutes(http_server, scheduler);
    if (Status s = http_server.Start(*http_address); !s.ok()) {
      std::cerr << "wla3-coordinator: " << s.ToString() << "\n";
      scheduler.Stop();
      return 1;
    }
    WLA3_LOG(kInfo, "coordinator") << "dashboard on http://" << http_address->host << ":"
                                   << http_server.port() << "/ (API /api/jobs, /metrics)";
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  WLA3_LOG(kInfo, "coordinator") << "ready: db " << db << ", artifacts " << opts.artifact_dir
                                 << ", domain " << dds_opts->participant.domain << ", profile "
                                 << dds_opts->participant.profile;
  while (!g_stop) {
    std::unique_lock<std::mutex> lock(g_mu);
    g_cv.wait_for(lock, std::chrono::milliseconds(100));
  }
  WLA3_LOG(kInfo, "coordinator") << "stopping";
  http_server.Stop();
  scheduler.Stop();
  return 0;
}
