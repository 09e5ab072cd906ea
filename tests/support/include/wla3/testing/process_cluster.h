// A real local cluster for multi-process tests: wla3-coordinator and wla3-worker
// processes on a private DDS domain in a temporary folder, and the `wla3` CLI run
// against it. Every process is killed and reaped on destruction.
//
//   ProcessCluster c(2);                  // or ProcessCluster(Options{...})
//   ASSERT_TRUE(c.Start().ok()) << c.Logs();
//   RunResult r = c.Cli({"submit", RepoDir() + "/deploy/jobs/doctor.yaml"});
//   c.KillCoordinator();  ... c.StartCoordinator();   // same --db: a restart
//
// Not thread-safe. Binaries come from BinDir() (ctest sets WLA3_BIN_DIR).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "wla3/testing/support.h"

namespace wla3::testing {

class ProcessCluster {
 public:
  struct Options {
    int workers = 2;  // started by Start(): w1, w2, ...
    // Worker liveliness lease for every process (env WLA3_LEASE_MS). Unit: ms. The
    // default, as in production: shorter leases expire spuriously on a loaded machine.
    int64_t lease_ms = 3000;
    std::string profile = "local";
    std::map<std::string, std::string> env;  // extra environment for every process
    std::vector<std::string> worker_args;    // extra flags for every worker
    std::vector<std::string> coordinator_args;  // extra flags for the coordinator
    std::map<std::string, std::string> coordinator_env;  // and its extra environment
  };
  explicit ProcessCluster(Options options);
  // Default options with `workers` workers.
  explicit ProcessCluster(int workers) : ProcessCluster(WithWorkers(workers)) {}
  static Options WithWorkers(int workers) {
    Options o;
    o.workers = workers;
    return o;
  }
  ~ProcessCluster();

  // StartCoordinator, then `workers` workers, then waits until the coordinator lists
  // them all (bounded).
  Status Start();
  // Waits for the process's "ready" line (bounded, 20 s).
  Status StartCoordinator();
  // `extra` flags and `env` (over Options::env) for this worker only.
  Status StartWorker(const std::string& name, const std::vector<std::string>& extra = {},
                     const std::map<std::string, std::string>& env = {});
  void KillCoordinator();  // SIGKILL, reaped
  ChildProcess* coordinator() { return coordinator_.get(); }
  // With coordinator_args "--http HOST:0": the URL its log names ("http://HOST:PORT"), or
  // "" when it names none.
  std::string CoordinatorHttpUrl() const;
  ChildProcess* worker(const std::string& name);
  // Until `wla3 workers --json` lists `n` alive workers in `state` ("" = any).
  bool WaitForWorkers(int n, const std::string& state, Deadline deadline);

  // Runs `wla3 <args>` on this cluster's domain.
  RunResult Cli(const std::vector<std::string>& args, int64_t timeout_ms = 60000);
  // `wla3 --json <args>` parsed; an empty object when the output is not JSON.
  std::string CliJson(const std::vector<std::string>& args, int* exit_code = nullptr);

  std::map<std::string, std::string> Env() const;
  const std::string& dir() const { return dir_.path(); }
  int domain() const { return domain_; }
  // Every process's output, for failure messages.
  std::string Logs() const;

 private:
  Options options_;
  TempDir dir_;
  int domain_;
  std::unique_ptr<ChildProcess> coordinator_;
  int coordinator_runs_ = 0;
  std::map<std::string, std::unique_ptr<ChildProcess>> workers_;
  std::vector<std::string> old_logs_;
};

}  // namespace wla3::testing
