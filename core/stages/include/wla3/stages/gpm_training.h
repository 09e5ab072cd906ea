// What the lacwm, gpm_mid and gpm_post stages share: the training-loop run with
// progress reports, periodic checkpoints (rank 0) and resumption (docs/gpm.md).
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/jobs/stage_schema.h"
#include "wla3/stages/stage.h"
#include "wla3/stages/training_loop.h"

namespace wla3::stages {

struct StageTraining {
  std::string name;                       // "lacwm", ... (messages, checkpoint file name)
  std::vector<std::string> branch_names;  // metric names per branch
  std::vector<float> branch_weights;
  bool normalise = true;  // the EMA normalisation of the loop
  int64_t total_steps = 0;
  int64_t step_offset = 0;  // steps already done (resumption)
  // Writes a checkpoint of the model at `global_step` to `path`.
  std::function<Status(int64_t global_step, const std::string& path)> save;
};

struct StageTrainingResult {
  TrainingResult result;
  std::vector<float> first_loss;  // global branch losses of the first step run
  std::string final_checkpoint;   // <artifact_dir>/<name>.ckpt (written by rank 0)
};

// Runs TrainingLoop over a stage transport with the loop options read from the stage
// options learning_rate, weight_decay, ema_rho (when present), hash_every, timeout_ms,
// lease_ms and min_world; checkpoints every checkpoint interval and at the end.
Expected<StageTrainingResult> RunStageTraining(StageContext& ctx, DataParallelModel* model,
                                               const StageTraining& t, int64_t global_batch);

// "null" for NaN / Inf (a branch without targets), else the number.
std::string JsonValue(double v);

}  // namespace wla3::stages
