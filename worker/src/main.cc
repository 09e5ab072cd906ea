// wla3-worker: runs stage attempts assigned by the coordinator.
//
//   wla3-worker --name w1 [--domain N] [--profile local] [--drain-timeout-ms 30000]
//
// SIGTERM/SIGINT drain it: it takes no new work, finishes the running attempt within
// --drain-timeout-ms or hands it back to the coordinator, then exits 0.
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <thread>

#include <CLI/CLI.hpp>

#include "wla3/common/command_line.h"
#include "wla3/common/log.h"
#include "wla3/jobs/process_flags.h"
#include "wla3/worker/worker.h"

namespace {
volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }
}  // namespace

int main(int argc, char** argv) {
  using namespace wla3;
  CLI::App app{"wla3-worker: runs wla3 stage attempts"};
  jobs::ProcessFlags flags;
  flags.Add(app, "wla3-worker");
  worker::WorkerOptions opts;
  int64_t drain_ms = 30000;
  app.add_option("--name", opts.worker_id, "worker id, unique in the cluster")->required();
  app.add_option("--data-root", opts.paths.data_roots,
                 "a folder whose files stages may read by absolute path (repeatable); "
                 "relative paths name the job's own artifacts");
  app.add_option("--drain-timeout-ms", drain_ms,
                 "on SIGTERM, how long the running attempt may take before it is handed back")
      ->capture_default_str();
  app.add_option("--progress-interval-ms", opts.progress_interval_ms,
                 "least time between progress reports")
      ->capture_default_str();
  constexpr double kGiB = double(int64_t{1} << 30);  // the flags are in GiB, the options in bytes
  double max_job_gib = double(opts.max_job_artifact_bytes) / kGiB;
  app.add_option("--max-job-artifact-gib", max_job_gib,
                 "the most a job's artifact folder may hold while it runs here; past it the "
                 "attempt fails with the sizes (0: no limit)")
      ->capture_default_str();
  double max_total_gib = double(opts.max_artifact_bytes) / kGiB;
  app.add_option("--max-artifact-gib", max_total_gib,
                 "the most the artifacts of all jobs may hold together; past it, an attempt "
                 "whose job is adding to them fails with the sizes (0: no limit)")
      ->capture_default_str();
  app.footer(Examples(
      {"wla3-worker --name w1", "wla3-worker --name gpu-host-2 --domain 42 --profile lan"}));
  if (auto rc = ParseCommandLine(app, argc, argv)) return *rc;
  opts.max_job_artifact_bytes = static_cast<int64_t>(max_job_gib * kGiB);
  opts.max_artifact_bytes = static_cast<int64_t>(max_total_gib * kGiB);
  auto dds_opts = flags.Resolve();
  if (!dds_opts.ok()) {
    std::cerr << "wla3-worker: " << dds_opts.status().ToString() << "\n";
    return 2;
  }
  if (Status s = opts.Validate(); !s.ok()) {
    std::cerr << "wla3-worker: " << s.ToString() << "\n";
    return 2;
  }
  // The coordinator takes a worker's statuses and reports only from the identity of its
  // name (core/jobs/dds_transport.cc).
  if (dds_opts->participant.profile == "secure" &&
      dds_opts->participant.identity != opts.worker_id) {
    std::cerr
        << "wla3-worker: under the secure profile a worker's --name is its identity; got --name '"
        << opts.worker_id << "' and --identity '" << dds_opts->participant.identity << "'\n";
    return 2;
  }
  opts.dds = &dds_opts->participant;
  auto transport = jobs::MakeDdsWorkerTransport(*dds_opts);
  if (!transport.ok()) {
    std::cerr << "wla3-worker: " << transport.status().ToString() << "\n";
    return 1;
  }
  worker::Worker w(opts, transport->get(), &stages::StageRegistry::Builtin());
  if (Status s = w.Start(); !s.ok()) {
    std::cerr << "wla3-worker: " << s.ToString() << "\n";
    return 1;
  }
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  while (!g_stop) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  bool clean = w.Drain(Deadline::InMillis(drain_ms));
  if (!w.Stop()) {
    // Its thread is stuck where no token reaches: leave now, bounded, rather than wait
    // forever; the coordinator reschedules the attempt from its checkpoint.
    WLA3_LOG(kError, "worker") << "stopped with an attempt still running; exiting";
    std::fflush(nullptr);
    std::_Exit(3);
  }
  WLA3_LOG(kInfo, "worker") << "stopped" << (clean ? "" : " (handed an attempt back)");
  return 0;
}
