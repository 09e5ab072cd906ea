// The eval stage's options (stage_schemas_tools.cc "eval"), read once into a typed struct and
// checked where the schema cannot: each value's range is the schema's, combinations are
// checked here. Private to core/stages; the stage (eval_stage.cc), its runner
// (eval_runner.cc) and its report (eval_report.cc) read this instead of string keys.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/jobs/stage_schema.h"

namespace wla3::stages {

struct EvalOptions {
  std::string policy;      // gpm, zero or expert (the scripted oracle)
  std::string checkpoint;  // policy gpm only; resolved against the artifact folder
  std::vector<std::string> tasks, settings;  // "all" expanded
  int episodes = 0;                          // per task and setting, seeds seed..
  uint64_t seed = 0;
  int fit_episodes = 0;  // per task, standard setting, training seeds fit_seed..; 0: none
  uint64_t fit_seed = 0;
  std::string select_from;  // resolved; empty: no checkpoint selection
  int select_episodes = 0;  // per task and candidate, validation seeds select_seed..
  uint64_t select_seed = 0;
  int flow_steps = 0;
  double noise_scale = 1;
  bool rtc = false;
  int max_steps = 0;
  double episode_timeout_s = 0;
  double rate_hz = 0;
  bool lockstep = false;
  int lockstep_latency_steps = 0;
  double refill = 0;
  std::string blend;
  int image_size = 0;
  int videos = 0;
  std::string takeover_text;        // as written, handed to wla3-g1sim run
  std::vector<int> takeover_steps;  // ascending control steps; empty: none
  int64_t policy_timeout_ms = 0, start_timeout_ms = 0, gather_timeout_ms = 0;

  // Errors (InvalidArgument, naming the options): lockstep with rate_hz > 0; takeover_steps
  // that are not ascending steps in 1..100000, or without lockstep or fit_episodes;
  // select_from without policy gpm; validation seeds that overlap the evaluation or fit
  // seeds.
  static Expected<EvalOptions> FromStage(const jobs::StageOptions& so,
                                         const std::string& artifact_dir);
};

// Seeds [first, first + n) as "a–b".
std::string SeedRange(uint64_t first, int n);

}  // namespace wla3::stages
