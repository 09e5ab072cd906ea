// Open-loop robot-action error of a GPM on held-out demos, beside the baselines a user
// needs to read it: the same chunks scored against what the policy should beat.
//
//   OpenLoopEvaluation ev = EvaluateOpenLoop(model, held_out, training, {.stride = 10});
//   ev.policy.joint_rmse_rad   vs  ev.hold_state.joint_rmse_rad, ev.nearest_demo...
//
// For every `stride`-th step t of every held-out episode with robot actions, the policy
// samples one chunk (flow_steps Euler steps, noise seeded by (seed, item)) and every
// predictor is scored on the chunk's valid, existing coordinates (rows t..t+29 that the
// demo has):
//   policy        the GPM's chunk
//   mean_action   the training mean action (0 in the policy's standardised units)
//   hold_state    every row = the current state (G1 and UMI states have the action's
//                 layout: a robot holding still)
//   nearest_demo  the 30 actions that followed the training step whose standardised
//                 state is nearest the current one, among training episodes of the same
//                 embodiment and task (the last action repeats past a demo's end): what
//                 replaying a memorised trajectory keyed on proprioception gives.
// Scores: mse in the standardised units (per coordinate) and, for agibot_g1 rows, the
// native-unit RMSE of the 14 joints (rad) and the 2 gripper widths (m); NaN where a
// predictor has nothing to score. A policy that does not beat hold_state and
// nearest_demo has learned nothing the closed loop can use.
#pragma once

#include <cstdint>
#include <vector>

#include "wla3/models/gpm/data.h"
#include "wla3/models/gpm/gpm.h"

namespace wla3::stages {

struct OpenLoopScore {
  double mse = 0;             // standardised units, per valid coordinate
  double joint_rmse_rad = 0;  // agibot_g1 rows; NaN without any
  double gripper_rmse_m = 0;  // agibot_g1 rows; NaN without any
};

struct OpenLoopEvaluation {
  int64_t chunks = 0;
  double coordinates = 0;
  OpenLoopScore policy, mean_action, hold_state, nearest_demo;
  // The first row of each chunk only (what the robot executes first), standardised.
  double mse_first_step = 0;
  double mse_first_step_mean_action = 0;
  // locate_object models: the object head's error on the held-out samples it trains on
  // (those that record the object; with locate_at_rest, those where it still rests), as the root
  // mean squared 3-D distance in metres, beside that of always answering the training mean (the
  // head's standardisation); NaN otherwise.
  double object_rmse_m = 0;
  double object_rmse_m_mean = 0;
  // The same on each held-out demo's first step only: where the object stands before
  // anything moved it, which is what the reach has to find.
  double object_rmse_m_start = 0;
  double object_rmse_m_start_mean = 0;
};

struct OpenLoopOptions {
  int stride = 10;      // every k-th step. REQUIRES: >= 1
  int flow_steps = 10;  // Euler steps per chunk. REQUIRES: >= 1
  uint64_t seed = 7;    // noise seed
};

// `training` may be empty (nearest_demo is then NaN throughout).
OpenLoopEvaluation EvaluateOpenLoop(const models::gpm::GpmModel& model,
                                    const std::vector<models::gpm::PolicyEpisode>& held_out,
                                    const std::vector<models::gpm::PolicyEpisode>& training,
                                    const OpenLoopOptions& options);

}  // namespace wla3::stages
