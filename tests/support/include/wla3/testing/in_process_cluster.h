// A whole control plane in one process, over the in-process transport: a coordinator
// (Scheduler + SQLite JobStore) and workers as threads, plus a client transport. For
// unit tests of scheduling, workers, stages and the CLI without DDS. Link
// `wla3_test_cluster`.
//
//   InProcessCluster cluster({.db_path = dir.File("jobs.db"), .artifact_dir = dir.path()});
//   ASSERT_TRUE(cluster.StartCoordinator().ok());
//   ASSERT_TRUE(cluster.AddWorker("w1").ok());
//   auto job = cluster.Submit(yaml);                            // Expected<std::string>
//   EXPECT_TRUE(cluster.WaitForJobState(*job, "succeeded", Deadline::InMillis(10000)));
//   cluster.KillWorker("w1");         // as kill -9: the coordinator hears it is lost
//   cluster.StopCoordinator();        // and StartCoordinator() again: a restart
//
// Not thread-safe: drive it from the test's thread.
#pragma once

#include <map>
#include <memory>
#include <string>

#include "wla3/common/clock.h"
#include "wla3/common/status.h"
#include "wla3/coordinator/job_store.h"
#include "wla3/coordinator/scheduler.h"
#include "wla3/jobs/in_process_transport.h"
#include "wla3/stages/stage_registry.h"
#include "wla3/worker/worker.h"

namespace wla3::testing {

class InProcessCluster {
 public:
  struct Options {
    std::string db_path;       // REQUIRED
    std::string artifact_dir;  // REQUIRED
    int64_t adopt_grace_ms = 1000;
    int64_t tick_ms = 20;
    int max_unfinished_jobs = 1000;  // SchedulerOptions::max_unfinished_jobs
    // Stage implementations for workers added without their own. Not owned.
    const stages::StageRegistry* registry = &stages::StageRegistry::Builtin();
  };
  explicit InProcessCluster(Options options);
  ~InProcessCluster();  // workers, then the coordinator

  Status StartCoordinator();
  void StopCoordinator();
  Status AddWorker(const std::string& name, const stages::StageRegistry* registry = nullptr);
  // As kill -9 of the worker's process: the bus forgets it and tells the coordinator;
  // the Worker object is then torn down (its stage is cancelled, reports go nowhere).
  void KillWorker(const std::string& name);
  worker::Worker* GetWorker(const std::string& name);

  // Requests as the CLI sends them.
  Expected<jobs::ControlReplyMsg> Call(const std::string& op, const std::string& job_id = "",
                                       const std::string& spec_text = "",
                                       const std::string& args_json = "");
  // Submits `yaml`; the job id, or the refusal as a Status.
  Expected<std::string> Submit(const std::string& yaml);
  // The job's state from a status request ("" when the request failed).
  std::string JobState(const std::string& job_id);
  bool WaitForJobState(const std::string& job_id, const std::string& state, Deadline deadline);
  // Until the coordinator lists `n` alive idle workers (statuses arrive asynchronously).
  bool WaitForIdleWorkers(int n, Deadline deadline);

  jobs::InProcessBus& bus() { return bus_; }
  jobs::ClientTransport* client() { return client_.get(); }
  coordinator::JobStore* store() { return store_.get(); }
  coordinator::Scheduler* scheduler() { return scheduler_.get(); }  // null when stopped

 private:
  Options options_;
  jobs::InProcessBus bus_;
  std::unique_ptr<jobs::ClientTransport> client_;
  std::unique_ptr<coordinator::JobStore> store_;
  std::unique_ptr<jobs::CoordinatorTransport> coord_transport_;
  std::unique_ptr<coordinator::Scheduler> scheduler_;
  struct WorkerSlot {
    std::unique_ptr<jobs::WorkerTransport> transport;
    std::unique_ptr<worker::Worker> worker;
  };
  std::map<std::string, WorkerSlot> workers_;
};

}  // namespace wla3::testing
