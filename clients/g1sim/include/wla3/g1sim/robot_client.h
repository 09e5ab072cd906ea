// The simulator as a DDS robot (RunRobot), speaking the chunk protocol of the robot
// topics (robot_topics.h, docs/topics.md "Robot topics").
//
// An observation is also the robot's request for a chunk: the robot publishes one when
// fewer than refill × chunk-length actions are queued (and again when the answer is
// later than the chunk deadline, or kRetryAfterRejectMs after its answer was refused).
// Received chunks are checked (action_queue.h), dropped
// when late or answering an observation older than one already executed, and blended
// into the queue. The simulator does not advance while the queue is empty (a simulated
// robot can wait; the time spent waiting is counted), nor, with `lockstep`, while a
// request is outstanding; every wait is bounded.
//
// Fast DDS types stay in the .cc files; callers pass a Participant.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/g1sim/action_queue.h"
#include "wla3/g1sim/renderer.h"
#include "wla3/g1sim/robot_topics.h"
#include "wla3/g1sim/rollout_video.h"
#include "wla3/g1sim/task.h"

namespace wla3::dds {
class Participant;
}

namespace wla3::g1sim {

// A request whose answer failed the checks is repeated after this long (not after the
// whole chunk deadline, which would idle the robot that long).
inline constexpr int64_t kRetryAfterRejectMs = 100;

struct RobotOptions {
  std::vector<Task> tasks{Task::kEraser};
  std::vector<Setting> settings{Setting::kStandard};
  int episodes = 1;   // per task and setting. REQUIRES: >= 1
  uint64_t seed = 0;  // first seed; episode i uses seed + i
  // Key of this robot on the robot topics. Default (empty): "g1sim-<pid>".
  std::string robot_id;
  // The ROS 2 namespace of this robot's topics (robot_topics.h): "" or "/" the shared
  // rt/wla3/..., "g1a" rt/g1a/wla3/... (a policy service must serve it: wla3-policy
  // --namespaces). REQUIRES: a valid namespace. Default: ""
  std::string ns;
  double refill = 0.5;               // request when queued < refill × chunk length. Default: 0.5
  std::string blend = "latest";      // "latest" or "average". Default: latest
  int64_t chunk_deadline_ms = 2000;  // drop chunks whose observation is older. Default: 2000
  double episode_timeout_s = 120;    // wall-clock bound per episode. Default: 120
  int max_steps = 450;               // control-step bound per episode (15 s). Default: 450
  int success_hold = 5;              // steps the goal must hold to count as success. Default: 5
  // No accepted chunk for this long (or no policy subscribed at the start): the run
  // fails with Unavailable. Default: 20000.
  int64_t policy_timeout_ms = 20000;
  // The policy service whose chunks the robot executes; a chunk written by any other
  // participant is dropped and counted (rejected_untrusted), and the first from each
  // such participant is logged with its GUID.
  //  - trust_service: the participant whose PolicyStatus (rt/wla3/policy_status) carries
  //    this service_id (wla3-policy --service-id); a service restarted with the same id
  //    is trusted once its status arrives. On the plain profiles this keeps a robot from
  //    acting on a neighbour's policy by mistake; it does not stop a participant that
  //    forges the id (anyone may write there).
  //  - trust_identity: under the secure profile only, a participant authenticated as
  //    this identity ("policy-1"): its GUID is bound to its certificate
  //    (dds::GuidBelongsTo), which no other participant can claim.
  // Both set: both must hold. Default: none (chunks from any writer on the domain).
  std::string trust_service;
  std::string trust_identity;
  // The robot's own joint bounds (ChunkLimits::max_step_jump, max_jump), rad: between
  // consecutive rows of a chunk, and from the current state to the row executed next. A
  // policy service checks tighter ones before it publishes (wla3-policy --max-jump,
  // --max-step-jump); these are the robot's hard stop for a service that is broken or
  // is not the one it trusts, looser so that they never second-guess a working one.
  // REQUIRES: > 0. Default: 0.5 per step, 1.0 from the state.
  double max_step_jump = 0.5;
  double max_jump = 1.0;
  // Subscribers of rt/wla3/episode_results (an evaluator, a recorder of results) the
  // robot waits for, within policy_timeout_ms, before its first episode; a short run
  // could otherwise end before a consumer started at the same time has discovered it.
  // Results are kept (transient-local) while the robot runs either way. Default: 0
  int result_readers = 0;
  // Control rate the simulator is paced to; 0 runs as fast as chunks arrive. Default: 30
  double rate_hz = 30;
  // Simulated latency instead of the real one: a chunk requested at step s is applied at
  // step s + lockstep_latency, exactly (from its row lockstep_latency, the row that
  // answers that step); the robot acts on its queue until then and waits there for the
  // answer if it has not come (an answer that comes earlier waits in the inbox). An
  // episode then depends on the policy's answers alone, not on its speed or the
  // machine's load (a deterministic evaluation; the policy service seeds a simulated
  // episode's noise by scene and step). Latency 1 is a 30 Hz robot whose policy answers
  // within a control period. The wall-clock chunk deadline drops nothing (a request
  // lost on the best-effort topic is still repeated after it); policy_timeout_ms bounds
  // the wait. REQUIRES: rate_hz == 0; 0 <= lockstep_latency < the chunk length (30).
  // Default: false, latency 1
  bool lockstep = false;
  int lockstep_latency = 1;
  RenderOptions render;  // cameras of the observations. Default: 64×64 with depth
  // Rollout videos (rollout_video.h): with video_dir set, the first video_episodes
  // episodes of each task × setting are also written there as
  // <task>_<setting>_<seed>.mp4. The episodes run exactly as they would without.
  // Default: none; 1 per task × setting once video_dir is set.
  std::string video_dir;
  int video_episodes = 1;
  RolloutVideoOptions video;
  // Expert takeovers, the data of DAgger: with takeover_dir set, at each control step in
  // takeover_steps that the episode reaches, the scripted expert takes over a copy of the
  // simulation (Sim::CopyStateFrom) and runs from that state to its plan's end
  // (RunExpertFrom: a pick from where the object lies, or the rest of the task from a
  // hand that holds it), and the recording (cameras as in `render`) is written to
  // takeover_dir as TakeoverFileName(). A state the expert cannot plan from (the object
  // out of the acting arm's reach) is counted and skipped. The policy's episode then goes
  // on from the original, so it ends as it would without; the time a takeover takes is
  // not counted against episode_timeout_s or policy_timeout_ms. REQUIRES: lockstep (a
  // takeover stalls the robot, which must not change what the policy sees); steps
  // ascending within 1..max_steps - 1. Default: none.
  std::string takeover_dir;
  std::vector<int> takeover_steps;
  Status Validate() const;
};

// Counts of what the robot did with the chunks it received (whole run).
struct RobotCounters {
  int64_t observations = 0;     // published
  int64_t chunks_received = 0;  // for this robot
  int64_t chunks_accepted = 0;
  std::array<int64_t, kNumChunkRejects> rejected{};  // by ChunkReject
  int64_t other_robot = 0;          // chunks addressed to another robot_id (ignored)
  int64_t other_episode = 0;        // answers to an earlier episode (ignored)
  int64_t unknown_observation = 0;  // answers an obs seq/step this robot never sent
  int64_t rerequested = 0;          // requests repeated because their answer was refused
  int64_t inbox_overflow = 0;       // dropped because the client fell behind
  int64_t wait_ms = 0;              // time the simulator waited on an empty queue
  int64_t rejected_total() const;
  std::string ToString() const;  // "observations=.. chunks_received=.. ..."
};

struct RobotEpisode {
  Task task = Task::kEraser;
  Setting setting = Setting::kStandard;
  uint64_t seed = 0;
  uint64_t episode_id = 0;
  bool success = false;
  int steps = 0;
  std::string reason;  // "success", "step_limit", "timeout"
  // The first step after which either hand held the object, -1 if none did: tells a
  // failure that never reached the object from one that lost it on the way.
  int grasp_step = -1;
  // How close a hand came to the object before the first grasp (the whole episode when
  // none): the smallest distance in metres between either hand's tool centre point and
  // the object's centre, and the arm that came closest. A failure that missed by a
  // centimetre is imprecise; one that missed by ten did not find the object. The
  // expert's own reaches end within a few millimetres.
  double reach_error_m = 0;
  Arm reach_arm = Arm::kLeft;
  Arm scene_arm = Arm::kLeft;  // the arm the scene's expert uses
  // Hash64 of the robot's native state (bytes of the doubles) when the episode ended: two
  // runs that executed the same actions report the same value.
  uint64_t state_hash = 0;
  std::string video;  // the rollout video's file name in video_dir; empty: none
  // Expert takeovers recorded (RobotOptions::takeover_steps), how many of them reached
  // the goal, and the takeover steps the expert could not plan from.
  int takeovers = 0, takeover_successes = 0, takeovers_unplanned = 0;
};

// The file name of an episode's rollout video: "<task>_<setting>_<seed>.mp4".
std::string RolloutVideoName(Task task, Setting setting, uint64_t seed);
// The file name of an expert takeover's recording: "<task>_<setting>_g1_<seed>_t<step>.h5".
std::string TakeoverFileName(Task task, Setting setting, uint64_t seed, int step);

struct RobotReport {
  std::vector<RobotEpisode> episodes;
  RobotCounters counters;
  // Markdown table: task, setting, seeds, episodes, successes, success rate.
  std::string SuccessTable() const;
  // Lowest success rate of any task (over all settings), in [0, 1].
  double MinTaskRate() const;
};

// Runs the episodes against whatever policy answers on the participant's domain.
// `stop` (optional) ends the run early with Cancelled. Errors: InvalidArgument
// (options), Unavailable (no policy, or no chunk within policy_timeout_ms), Internal
// (simulator).
Expected<RobotReport> RunRobot(dds::Participant& participant, const RobotOptions& options,
                               const std::atomic<bool>* stop = nullptr);

}  // namespace wla3::g1sim
