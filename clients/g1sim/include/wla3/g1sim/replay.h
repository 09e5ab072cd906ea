// Replays a recorded g1 episode in process, through the path a policy's chunks take in
// the robot client (robot_client.h): the debugging tool behind `wla3-g1sim replay`.
//
//   Expected<ReplayResult> r = ReplayEpisodeFile("eps/eraser_standard_g1_3.h5", {});
//   if (r.ok() && !r->Agrees()) ...the loop and the recording disagree...
//
// The scene is rebuilt from the file's task, setting and seed and settled
// (episode_rules.h). The recorded actions (action/joint/position and
// action/effector/position) are then cut into chunks as an instant policy would answer:
// whenever the queue asks for a refill at step s, a chunk whose row i is the recorded
// action of step s + i is checked (CheckChunk, against the simulator's limits), pushed
// into an ActionQueue and popped one action per control step, until every recorded step
// has run. Success is judged as RunRobot judges it (SuccessHold over Sim::TaskSuccess),
// and the simulator's native state before each step is compared with the recorded one.
//
// Agreement of the flags and a state deviation at float precision show that the loop's
// chunk path and the recorder drive the simulator the same way; a difference points to
// one of them (or to a file recorded by another version of the simulator).
//
// Not thread-safe (HDF5 reading is process-global); one replay at a time per process.
#pragma once

#include <cstdint>
#include <string>

#include "wla3/common/status.h"
#include "wla3/g1sim/action_queue.h"
#include "wla3/g1sim/robot_client.h"
#include "wla3/g1sim/task.h"

namespace wla3::g1sim {

// `horizon` stands for the policy's chunk length; the other settings are run's
// (RobotOptions) and default to run's values.
struct ReplayOptions {
  int horizon = kChunkHorizonMax;                  // rows per chunk. REQUIRES: 1..30. Default: 30
  double refill = RobotOptions{}.refill;           // REQUIRES: 0..1
  std::string blend = RobotOptions{}.blend;        // "latest" or "average"
  int success_hold = RobotOptions{}.success_hold;  // REQUIRES: >= 1
  Status Validate() const;
};

struct ReplayResult {
  std::string path;
  Task task = Task::kEraser;
  Setting setting = Setting::kStandard;
  uint64_t seed = 0;
  int steps = 0;           // recorded steps (all of them are replayed unless `rejected`)
  int replayed_steps = 0;  // steps executed
  bool recorded_success = false;
  bool replayed_success = false;
  int success_step = 0;  // steps executed when the goal had held long enough; 0: never
  // Largest |state - recorded state| over the 16 native coordinates (14 joints in rad,
  // 2 gripper widths in m) and every replayed step.
  double max_state_deviation = 0;
  // Non-empty when CheckChunk refused a chunk of recorded actions (a policy sending it
  // would be refused too); the replay stops at that step.
  std::string rejected;
  bool Agrees() const { return rejected.empty() && replayed_success == recorded_success; }
};

// Replays one file. Errors (the message names the file): InvalidArgument for options or
// an episode that cannot be replayed (not of the g1 family, unknown task or setting,
// negative seed, no steps, misshapen action or state arrays); NotFound for a missing
// file or array; IoError or Corruption from reading the file; the simulator's error
// when its model cannot be built.
Expected<ReplayResult> ReplayEpisodeFile(const std::string& path, const ReplayOptions& options);

// "replay FILE task T setting S seed K steps N recorded_success 0|1 replayed_success 0|1
// success_step M max_state_dev D agree|DIFFERS[ rejected: WHY]".
std::string ReplayLine(const ReplayResult& r);

}  // namespace wla3::g1sim
