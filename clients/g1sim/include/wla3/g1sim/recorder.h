// Runs scripted-expert episodes in the simulator and (optionally) records them as
// episode files (core/data) for a data family:
//   g1    head + both wrist cameras with depth, joint/effector/lift/head/end-pose state,
//         joint and gripper actions, primitive labels;
//   human the head camera only, showing a human hand (no state, no actions);
//   umi   the acting hand-held gripper's camera, its pose and opening (no arm state).
#pragma once

#include <cstdint>
#include <string>

#include "wla3/common/status.h"
#include "wla3/data/episode.h"
#include "wla3/g1sim/expert.h"
#include "wla3/g1sim/renderer.h"
#include "wla3/g1sim/task.h"

namespace wla3::g1sim {

struct EpisodeOptions {
  Task task = Task::kEraser;
  Setting setting = Setting::kStandard;
  Family family = Family::kG1;
  uint64_t seed = 0;
  RenderOptions render;       // camera size; Default: 64×64 with depth
  int max_steps = 450;        // episode timeout in control steps; Default: 450 (15 s)
  int success_hold = 5;       // steps the goal must hold after the plan ends; Default: 5
  double expert_noise = 1.0;  // Default: 1
  // > 0: stop after this many steps and mark the recording partial (a prefix of the
  // demonstration; reach and grasp end near step 110). 0: the whole episode. Default: 0
  int partial_steps = 0;
  // RunExpertFrom: the control step of the policy's episode whose state the expert takes
  // over (recorded as the episode's takeover_step); 0: the scene's start. Default: 0
  int64_t takeover_step = 0;
  Status Validate() const;
};

struct EpisodeOutcome {
  bool success = false;
  bool partial = false;  // stopped at EpisodeOptions::partial_steps before the goal
  int steps = 0;
  Arm arm = Arm::kLeft;
  ExpertStats expert;
};

// Runs one expert episode. With `record` non-null, renders every step and fills it in
// the layout of docs/data-format.md (without rendering it runs physics only).
Expected<EpisodeOutcome> RunExpertEpisode(const EpisodeOptions& options, data::Episode* record);

// Runs the expert from the current state of `sim` (a takeover: it plans from there, see
// expert.h) until its plan ends and the goal holds, or options.max_steps more steps, and
// records those steps like RunExpertEpisode (the recording's step 0 is the takeover
// state; record->attrs.takeover_step is options.takeover_step). options.task, setting, family and
// seed must be the scene's; the renderer is built on `sim`, whose model must have been built with
// options.render's size. The expert's noise stream is seeded by the seed and the takeover step, so
// two takeovers of one episode do not repeat each other's noise. Errors: InvalidArgument (options,
// or a scene other than sim's), the expert's (an unreachable target).
Expected<EpisodeOutcome> RunExpertFrom(Sim& sim, const EpisodeOptions& options,
                                       data::Episode* record);

// The file name of an episode: "<task>_<setting>_<family>_<seed>.h5".
std::string EpisodeFileName(const EpisodeOptions& options);

}  // namespace wla3::g1sim
