// The policy service without DDS: the per-robot queue, input checks, inference, real-time
// chunking, output checks, counters and per-robot status. server.h wires it to DDS.
//
//   PolicyEngine engine(*policy, options, &sink);
//   // DDS listener thread:   engine.Submit(std::move(obs), SteadyNanos());
//   // inference thread:      while (!stop) engine.ProcessOne(Deadline::InMillis(50));
//
// Queueing: one slot per robot. A newer observation of a robot replaces the one waiting in
// its slot (the latest observation wins; the replaced one is counted as superseded), and
// robots are served in the order their slots filled, so a chatty robot cannot starve the
// others. At most max_robots robots are tracked; observations of further robots are
// refused and counted, unless a tracked robot has sent nothing for idle_forget_s: it is
// forgotten to make room. The queue therefore never holds more than max_robots observations.
//
// Bad input (CheckObservation) puts the robot in the "error" state with the problem's code
// and publishes nothing for it; the next good observation returns it to "ok". Other robots
// are unaffected. A chunk that fails CheckChunk is not published: it is counted, reported
// in the robot's status and in a ChunkTiming record with rejected = true.
//
// Thread-safety: Submit() and Snapshot() may be called from any thread; ProcessOne() from
// one thread at a time (it calls the Policy and the sink).
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "wla3/common/clock.h"
#include "wla3/common/histogram.h"
#include "wla3/common/status.h"
#include "wla3/policy/checks.h"
#include "wla3/policy/policy.h"
#include "wla3/policy/rtc.h"

namespace wla3::policy {

struct EngineOptions {
  int max_robots = 16;  // robots served at once. REQUIRES: >= 1. Default: 16
  bool rtc = false;     // real-time chunking. Default: off
  // Chunk seeds derive from it and the robot, episode and obs seq (a simulated
  // episode: its scene and step).
  uint64_t seed = 0;
  // A robot silent for this long may be forgotten to make room for a new one. Unit: s.
  // REQUIRES: > 0. Default: 30
  double idle_forget_s = 30;
  // Output checks (checks.h). Limits default to the embodiment's.
  double max_jump = 0.6;
  double max_step_jump = 0.3;
  // Fraction of a coordinate's range within which an action beyond its limit is clamped
  // to it (OutputLimits::clamp_margin; counted per robot). REQUIRES: >= 0. Default: 1.
  double clamp_margin = 1.0;
  Status Validate() const;
};

// The addressing part of a published chunk.
struct ChunkHeader {
  std::string robot_id;
  uint64_t episode_id = 0;
  uint64_t seq = 0;  // per robot, from 1
  uint64_t obs_seq = 0;
  int64_t obs_stamp_ns = 0;
  uint32_t obs_step = 0;
  // The outlet the observation came in on (Submit's `route`, echoed): the server answers
  // through the namespace it read the observation from.
  uint32_t route = 0;
};

struct ChunkTimingRecord {
  std::string robot_id;
  uint64_t episode_id = 0;
  uint64_t chunk_seq = 0;  // 0 when rejected
  uint64_t obs_seq = 0;
  double queue_ms = 0, infer_ms = 0, check_ms = 0, write_ms = 0, service_ms = 0, obs_age_ms = 0;
  int flow_steps = 0;
  bool rtc_applied = false;
  int rtc_delay_steps = 0;
  bool rejected = false;
  std::string reject_reason;
};

struct RobotStatus {
  std::string robot_id;
  bool ok = true;
  std::string error_code, error_detail;
  uint64_t episode_id = 0, last_obs_seq = 0;
  uint64_t observations = 0, superseded = 0, bad_observations = 0;
  uint64_t chunks_published = 0, chunks_rejected = 0;
  uint64_t values_clamped = 0;  // action values saturated at a limit (ClampToLimits)
  std::string last_reject_reason;
};

// Upper bounds of the chunk-latency histogram's buckets, ms: one 30 Hz control period is
// 33 ms.
inline const std::vector<double> kChunkLatencyBucketsMs = {1,   2,   5,   10,   20,   33,  50,
                                                           100, 200, 500, 1000, 2000, 5000};

struct EngineSnapshot {
  uint64_t observations = 0, chunks_published = 0, chunks_rejected = 0, bad_observations = 0;
  uint64_t robots_refused = 0;
  // Observations not answered, by reason: CheckObservation's codes (bad input) and
  // "too_many_robots" (a new robot beyond max_robots).
  std::map<std::string, uint64_t> observations_refused_by_reason;
  // Chunks the output checks refused to publish, by CheckChunk's code.
  std::map<std::string, uint64_t> chunks_rejected_by_reason;
  // The service's own failures: "inference_failed", "publish_failed".
  std::map<std::string, uint64_t> failures_by_reason;
  // Observation received to chunk written, for every published chunk (ChunkTimingRecord
  // service_ms).
  Histogram chunk_latency_ms{kChunkLatencyBucketsMs};
  std::vector<RobotStatus> robots;  // by robot id
  uint64_t version = 0;             // grows whenever a robot's ok/error state changes
};

// Where the engine's results go; called on the ProcessOne() thread.
class EngineSink {
 public:
  virtual ~EngineSink() = default;
  // Publishes a checked chunk. Errors are logged and counted by the caller's transport.
  virtual Status PublishChunk(const ChunkHeader& header, const ChunkOut& chunk) = 0;
  virtual void PublishTiming(const ChunkTimingRecord& timing) = 0;
};

class PolicyEngine {
 public:
  // `policy` and `sink` must outlive the engine. REQUIRES: options.Validate() is OK.
  PolicyEngine(Policy& policy, const EngineOptions& options, EngineSink* sink);

  // Queues an observation (latest per robot wins). `received_ns`: SteadyNanos() at arrival.
  // `route`: where its chunk goes, handed back in ChunkHeader::route.
  void Submit(Observation obs, int64_t received_ns, uint32_t route = 0);
  // Waits until `deadline` for a queued observation and answers it. False when none came.
  bool ProcessOne(Deadline deadline);
  // Wakes a waiting ProcessOne().
  void Wake();
  EngineSnapshot Snapshot() const;
  const OutputLimits& limits() const { return limits_; }

 private:
  struct Pending {
    Observation obs;
    int64_t received_ns = 0;
    uint32_t route = 0;
  };
  // Inference-thread state of one robot.
  struct RobotState {
    uint64_t episode_id = 0;
    uint64_t chunk_seq = 0;
    bool has_prev = false;
    uint32_t prev_obs_step = 0;
    ChunkOut prev;
    // How often this episode's latest step has been asked for again (ChunkSeed).
    int64_t asked_step = -1;
    uint32_t asks_again = 0;
  };
  bool TakeNext(Deadline deadline, Pending* work);
  void CountRejected(const std::string& robot, const Problem& reject);
  void SetError(const std::string& robot, const Problem& p, bool bad_input);
  void SetOk(const std::string& robot);

  Policy& policy_;
  EngineOptions options_;
  EngineSink* sink_;
  OutputLimits limits_;
  int expected_dim_ = 0;
  DelayEstimator delay_;

  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, Pending> pending_;  // by robot
  std::deque<std::string> order_;           // robots with a pending observation, FIFO
  std::map<std::string, RobotStatus> status_;
  std::map<std::string, int64_t> last_seen_ns_;  // by robot: received_ns of the newest
  std::vector<std::string> forgotten_;           // robots whose inference state is to be dropped
  EngineSnapshot totals_;                        // robots left empty; filled by Snapshot()

  std::map<std::string, RobotState> robots_;  // ProcessOne() thread only
  ChunkOut out_;                              // reused
};

// Steady-clock nanoseconds (for Submit's received_ns).
int64_t SteadyNanos();
// Wall-clock nanoseconds since the Unix epoch.
int64_t WallNanos();

}  // namespace wla3::policy
