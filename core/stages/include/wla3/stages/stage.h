// The Stage interface: how a worker runs one rank of one attempt of a pipeline stage.
//
// A worker receives an assignment (job, stage, attempt, rank, world, generation,
// peers, seed, artifact dir, checkpoint to resume from), builds a StageContext, makes
// the stage from the StageRegistry (stage_registry.h) by kind and calls Run() on a
// thread of its own. The
// stage reports progress and metrics through ctx.reporter, checks ctx.cancel between
// units of work, writes checkpoints under ctx.CheckpointPath() and announces each
// complete one with ctx.reporter->Checkpoint(); a later attempt of the same stage (after
// a worker died) starts with ctx.attempt.resume_path set to the last announced one.
//
//   class MyStage final : public Stage {
//    public:
//     Expected<std::string> Run(StageContext& ctx) override {
//       int64_t steps = ctx.options.GetInt("steps");
//       for (int64_t s = ctx.attempt.resume_step; s < steps; ++s) {
//         if (ctx.cancel->cancelled()) return Status::Cancelled("cancelled at step " + ...);
//         ...;
//         ctx.reporter->Progress(s + 1, steps, {{"loss", loss}});
//       }
//       return std::string(R"({"loss": 0.1})");   // this rank's row of the result table
//     }
//   };
//
// Data-parallel stages find what they need in ctx.attempt: rank, world, generation
// (the membership epoch: every collective message carries it, stale ones are dropped),
// peers (worker ids by rank), job_id and seed; ctx.OpenTransport gives the rank its
// collective transport, made by the worker from its DDS settings (no stage reads them).
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "wla3/collective/transport/factory.h"
#include "wla3/common/clock.h"
#include "wla3/common/file.h"  // WriteFileAtomic, ReadFile: what stages write and read
#include "wla3/common/status.h"
#include "wla3/jobs/control_messages.h"
#include "wla3/jobs/stage_schema.h"

namespace wla3::stages {

// Who and what this attempt is (from the coordinator's assignment).
struct StageAttempt {
  std::string job_id;
  std::string attempt_id;  // unique per attempt ("job-3.s0.a2")
  int stage_index = 0;
  std::string stage_name;
  std::string stage_kind;
  std::string worker_id;  // this worker
  int rank = 0;           // 0 <= rank < world
  int world = 1;
  uint32_t generation = 0;          // membership epoch; grows with every attempt
  std::vector<std::string> peers;   // worker ids by rank; peers[rank] == worker_id
  uint64_t seed = 0;                // the job's seed
  std::string artifact_dir;         // the stage's folder, shared by attempts and ranks
  int64_t checkpoint_interval = 0;  // steps between checkpoints; 0: the stage decides
  std::string resume_path;          // checkpoint to resume from; empty: fresh start
  int64_t resume_step = 0;          // the step that checkpoint was taken at
};

// Flat numeric metrics of a progress report ("loss", "samples_per_s", ...).
using Metrics = std::map<std::string, double>;

// Where a stage reports. Thread-safe; calls are cheap (the worker throttles what it
// publishes, but the latest value always goes out).
class Reporter {
 public:
  virtual ~Reporter() = default;
  // `step` of `total` done (units: the stage schema's step_unit).
  virtual void Progress(int64_t step, int64_t total, const Metrics& metrics) = 0;
  // A human-readable line, shown by `wla3 logs` through the coordinator's events.
  virtual void Log(const std::string& line) = 0;
  // A complete checkpoint for `step` is at `path` (file or folder); only rank 0's
  // count for resumption.
  virtual void Checkpoint(int64_t step, const std::string& path) = 0;
};

// Set by the worker when the attempt must stop (cancelled job, lost peer, drain).
class CancellationToken {
 public:
  void Cancel() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      cancelled_ = true;
    }
    cv_.notify_all();
  }
  bool cancelled() const { return cancelled_.load(); }
  // Sleeps up to `d`; returns false (early) when cancelled.
  bool SleepFor(std::chrono::milliseconds d) {
    std::unique_lock<std::mutex> lock(mu_);
    return !cv_.wait_for(lock, d, [&] { return cancelled_.load(); });
  }

 private:
  std::atomic<bool> cancelled_{false};
  std::mutex mu_;
  std::condition_variable cv_;
};

// A round trip to the coordinator (DDS request/reply, or the in-process bus).
using EchoFn = std::function<Expected<jobs::EchoReplyMsg>(const jobs::EchoRequestMsg&, Deadline)>;

struct StageContext {
  StageAttempt attempt;
  jobs::StageOptions options;           // validated against the stage's schema, all present
  Reporter* reporter = nullptr;         // never null while Run() runs
  CancellationToken* cancel = nullptr;  // never null while Run() runs
  EchoFn echo;                          // set by the worker
  // Opens collective transports on the worker's DDS settings. Empty (in-process tests
  // without a domain of their own): shared memory on this host, on the default domain.
  collective::TransportFactory open_transport;
  // Host facts for result tables.
  std::string host;
  uint32_t cores = 1;

  // <artifact_dir>/checkpoints/step-<step>; the folder exists when this returns OK.
  Expected<std::string> CheckpointPath(int64_t step) const;
  // <artifact_dir>/rank-<rank>; created if missing.
  Expected<std::string> RankDir() const;
  // True when a checkpoint is due after `step` (every checkpoint_interval steps, or
  // every `fallback` steps when the interval is 0).
  bool CheckpointDue(int64_t step, int64_t fallback) const;
  // This rank's collective transport for this attempt, its peers declared lost after
  // `lease_ms` without a heartbeat (through open_transport).
  Expected<std::unique_ptr<collective::Transport>> OpenTransport(int64_t lease_ms) const;
};

class Stage {
 public:
  virtual ~Stage() = default;
  // Runs this rank to completion. Returns this rank's result: a JSON object whose
  // members become this rank's row in the job's result table. Errors: Cancelled when
  // ctx.cancel fired; anything else fails the attempt with that message (the
  // coordinator retries it up to max_attempts).
  virtual Expected<std::string> Run(StageContext& ctx) = 0;
};

// Resolves a path option: absolute as given, relative against `base` (a stage's artifact
// folder, so that "../0-record" names an earlier stage's output).
std::string ResolvePath(const std::string& base, const std::string& path);
// A comma-separated list of path options ("../0-record,../6-eval/takeover"), each
// resolved as ResolvePath does; empty items are skipped.
std::vector<std::string> ResolvePaths(const std::string& base, const std::string& paths);

}  // namespace wla3::stages
