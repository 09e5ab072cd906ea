#include "wla3/stages/gpm_training.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "wla3/stages/wlam_stage.h"

namespace wla3::stages {

std::string JsonValue(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << v;
  return s.str();
}

Expected<StageTrainingResult> RunStageTraining(StageContext& ctx, DataParallelModel* model,
                                               const StageTraining& t, int64_t global_batch) {
  const jobs::StageOptions& so = ctx.options;
  const int64_t remaining = t.total_steps - t.step_offset;
  if (remaining < 1) return Status::InvalidArgument(t.name + ": resume step past the last step");
  const int64_t lease_ms = so.GetInt("lease_ms");
  WLA3_ASSIGN_OR_RETURN(std::unique_ptr<collective::Transport> transport,
                        MakeStageTransport(ctx, lease_ms));
  TrainingLoopOptions lo;
  lo.steps = remaining;
  lo.global_batch = global_batch;
  lo.branch_weights = t.branch_weights;
  lo.normalise = t.normalise;
  if (so.Has("ema_rho")) lo.ema_rho = static_cast<float>(so.GetFloat("ema_rho"));
  lo.learning_rate = static_cast<float>(so.GetFloat("learning_rate"));
  lo.adamw.weight_decay = static_cast<float>(so.GetFloat("weight_decay"));
  lo.adamw.max_grad_norm = 1.0f;
  lo.hash_every = so.GetInt("hash_every");
  lo.timeout_ms = so.GetInt("timeout_ms");
  lo.membership.initial_world = ctx.attempt.world;
  lo.membership.max_world = std::max(ctx.attempt.world, 1);
  lo.membership.min_world =
      static_cast<int>(so.GetInt("min_world") > 0 ? so.GetInt("min_world") : ctx.attempt.world);
  lo.membership.lease_ms = lease_ms;
  TrainingLoop loop(model, transport.get(), lo);
  StageTrainingResult out;
  Status checkpoint_error = Status::Ok();
  Expected<TrainingResult> r = loop.Run(
      [&] { return ctx.cancel->cancelled(); },
      [&](const StepReport& s) {
        const int64_t global_step = s.step + 1 + t.step_offset;
        if (out.first_loss.empty()) out.first_loss = s.branch_loss;
        Metrics m = {{"world", s.world}, {"compute_ms", s.compute_ms}, {"comm_ms", s.comm_ms}};
        for (size_t b = 0; b < t.branch_names.size() && b < s.branch_loss.size(); ++b) {
          if (std::isfinite(s.branch_loss[b])) m["loss_" + t.branch_names[b]] = s.branch_loss[b];
          if (std::isfinite(s.ema[b])) m["ema_" + t.branch_names[b]] = s.ema[b];
        }
        ctx.reporter->Progress(global_step, t.total_steps, m);
        if (ctx.attempt.rank == 0 && global_step < t.total_steps &&
            ctx.CheckpointDue(global_step, std::max<int64_t>(t.total_steps / 4, 1))) {
          Expected<std::string> dir = ctx.CheckpointPath(global_step);
          if (!dir.ok()) {
            checkpoint_error = dir.status();
            return;
          }
          const std::string path = *dir + "/" + t.name + ".ckpt";
          Status st = t.save(global_step, path);
          if (st.ok()) {
            ctx.reporter->Checkpoint(global_step, path);
          } else {
            checkpoint_error = st;
          }
        }
      });
  if (!r.ok()) return r.status().WithContext(t.name + " rank " + std::to_string(ctx.attempt.rank));
  WLA3_RETURN_IF_ERROR(checkpoint_error.WithContext(t.name + " checkpoint"));
  out.result = *r;
  out.final_checkpoint = ctx.attempt.artifact_dir + "/" + t.name + ".ckpt";
  if (ctx.attempt.rank == 0) {
    std::error_code ec;
    std::filesystem::create_directories(ctx.attempt.artifact_dir, ec);
    WLA3_RETURN_IF_ERROR(
        t.save(t.total_steps, out.final_checkpoint).WithContext(t.name + " final checkpoint"));
    ctx.reporter->Checkpoint(t.total_steps, out.final_checkpoint);
  }
  return out;
}

}  // namespace wla3::stages
