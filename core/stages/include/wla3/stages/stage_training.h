// The training harness of every training stage (wlam, lacwm, gpm_mid, gpm_post): the
// collective transport of an attempt, and the training-loop run with progress reports,
// the metric history (metrics.jsonl), periodic checkpoints (rank 0) and resumption
// (docs/gpm.md "Checkpoints and resumption").
//
// Two ways to checkpoint:
//   exact       set model_config and arena (gpm_mid, gpm_post). RunStageTraining resumes
//               from ctx.attempt.resume_path itself and writes every periodic checkpoint
//               with the parameters, the AdamW moments and counters (section ADAM) and
//               the loop's step and per-branch loss EMA (TrainingLoopState, versioned,
//               in the STAT section's data cursor): a resumed attempt then continues
//               bitwise as the uninterrupted one. The final checkpoint holds the
//               parameters and step only (it is the trained model, not a resume point).
//   by caller   leave arena null (lacwm). The caller loads the parameters of the resume
//               checkpoint and sets step_offset; save writes what the caller chooses.
//               The loop continues at the batch of step_offset with fresh moments and EMA.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/jobs/stage_schema.h"
#include "wla3/nn/parameter_arena.h"
#include "wla3/stages/stage.h"
#include "wla3/stages/training_loop.h"

namespace wla3::stages {

struct StageTraining {
  std::string name;                       // "lacwm", ... (messages, checkpoint file name)
  std::vector<std::string> branch_names;  // metric names per branch
  std::vector<float> branch_weights;
  // The EMA normalisation of every branch, unless branch_normalise says per branch
  // (TrainingLoopOptions::normalise, branch_normalise).
  bool normalise = true;
  std::vector<bool> branch_normalise;
  int64_t total_steps = 0;
  // Exact checkpoints: the model's config string (nn::SaveCheckpoint) and the arena the
  // model trains; not owned, outlives the call.
  std::string model_config;
  nn::ParameterArena* arena = nullptr;
  // Checkpoints by the caller (arena null): steps already done, and a writer of a
  // checkpoint of the model at `global_step` to `path`.
  int64_t step_offset = 0;
  std::function<Status(int64_t global_step, const std::string& path)> save;
};

struct StageTrainingResult {
  TrainingResult result;
  std::vector<float> first_loss;  // global branch losses of the first step run
  std::string final_checkpoint;   // <artifact_dir>/<name>.ckpt (written by rank 0)
};

// Runs TrainingLoop over a stage transport with the loop options read from the stage
// options learning_rate, weight_decay, ema_rho (when present), lr_schedule with
// warmup_steps and min_learning_rate (when present; else a constant rate), hash_every,
// timeout_ms, lease_ms and min_world, and trace with trace_steps (rank-<r>/trace.json);
// checkpoints every checkpoint interval and at the end. Each step's rate is the progress metric
// "lr". Errors (besides the loop's): InvalidArgument (resume step at or past total_steps; neither
// arena nor save set), the checkpoint's own (NotFound, Corruption, FailedPrecondition for another
// model), with "<name> resume" or "<name> checkpoint" in front.
Expected<StageTrainingResult> RunStageTraining(StageContext& ctx, DataParallelModel* model,
                                               const StageTraining& t, int64_t global_batch);

// Writes `trace` to the attempt's rank-<r>/trace.json and logs where (or why not: a
// trace that cannot be written costs the trace, not the stage).
void WriteTrace(StageContext& ctx, const StepTrace& trace, const std::string& stage);

// "null" for NaN / Inf (a branch without targets), else the number.
std::string JsonValue(double v);

}  // namespace wla3::stages
