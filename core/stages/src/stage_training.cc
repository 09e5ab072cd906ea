#include "wla3/stages/stage_training.h"

#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>
#include <sstream>

#include "wla3/common/clock.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/stages/metrics_log.h"

namespace wla3::stages {

std::string JsonValue(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s << v;
  return s.str();
}

namespace {

// Loads an exact checkpoint into the arena and the loop. A checkpoint written before the
// optimiser and loop state were saved still resumes, from its parameters and step, with
// fresh moments and EMA; the log says so.
Status ResumeExactly(StageContext& ctx, const StageTraining& t, TrainingLoop* loop) {
  const std::string& path = ctx.attempt.resume_path;
  WLA3_ASSIGN_OR_RETURN(nn::CheckpointInfo info, nn::InspectCheckpoint(path));
  nn::LoadTargets targets;
  if (info.has_optimizer) targets.optimizer = &loop->optimizer();
  nn::TrainingState state;
  WLA3_RETURN_IF_ERROR(nn::LoadCheckpoint(path, t.model_config, *t.arena, &state, targets));
  TrainingLoopState ls;
  if (state.data_cursor.empty()) {
    ls.step = state.step;
  } else {
    Expected<TrainingLoopState> decoded = TrainingLoopState::Decode(state.data_cursor);
    if (!decoded.ok()) return decoded.status().WithContext("checkpoint " + path);
    ls = *decoded;
    if (ls.step != state.step) {
      return Status::Corruption("checkpoint " + path + ": step " + std::to_string(state.step) +
                                " but the loop state is at step " + std::to_string(ls.step));
    }
  }
  if (!info.has_optimizer || state.data_cursor.empty()) {
    std::string missing = info.has_optimizer ? "" : "AdamW moments";
    if (state.data_cursor.empty()) missing += missing.empty() ? "loss EMA" : " and loss EMA";
    ctx.reporter->Log(t.name + ": " + path + " (an older checkpoint) has no " + missing +
                      ": resuming at step " + std::to_string(ls.step) +
                      " from its parameters, with fresh " + missing);
  }
  return loop->Resume(ls);
}

Status SaveExactly(const StageTraining& t, const TrainingLoop& loop, int64_t global_step,
                   const std::string& path, bool resumable) {
  nn::TrainingState state;
  state.step = global_step;
  nn::CheckpointParts parts;
  if (resumable) {
    state.data_cursor = loop.state().Encode();
    parts.optimizer = &loop.optimizer();
  }
  return nn::SaveCheckpoint(path, t.model_config, *t.arena, state, parts);
}

// The training loop's options from the stage's options and the attempt: the schedule,
// AdamW, hashing, bounds and membership; with option trace, `*trace` is made and the
// loop records into it.
TrainingLoopOptions LoopOptions(const StageContext& ctx, const StageTraining& t,
                                int64_t global_batch, int64_t lease_ms,
                                std::optional<StepTrace>* trace) {
  const jobs::StageOptions& so = ctx.options;
  TrainingLoopOptions lo;
  lo.steps = t.total_steps;
  lo.global_batch = global_batch;
  lo.branch_weights = t.branch_weights;
  lo.normalise = t.normalise;
  lo.branch_normalise = t.branch_normalise;
  if (so.Has("ema_rho")) lo.ema_rho = static_cast<float>(so.GetFloat("ema_rho"));
  lo.learning_rate = static_cast<float>(so.GetFloat("learning_rate"));
  if (so.Has("lr_schedule")) {
    lo.schedule = ParseLearningRateSchedule(so.GetString("lr_schedule"));
    lo.warmup_steps = so.GetInt("warmup_steps");
    lo.min_learning_rate = static_cast<float>(so.GetFloat("min_learning_rate"));
  }
  lo.adamw.weight_decay = static_cast<float>(so.GetFloat("weight_decay"));
  lo.adamw.max_grad_norm = 1.0f;
  lo.hash_every = so.GetInt("hash_every");
  lo.max_skipped_steps = so.GetInt("max_skipped_steps");
  lo.timeout_ms = so.GetInt("timeout_ms");
  if (so.Has("overlap_exchange")) {
    lo.overlap = ParseExchangeOverlap(so.GetString("overlap_exchange"));
  }
  lo.membership.initial_world = ctx.attempt.world;
  lo.membership.max_world = std::max(ctx.attempt.world, 1);
  lo.membership.min_world =
      static_cast<int>(so.GetInt("min_world") > 0 ? so.GetInt("min_world") : ctx.attempt.world);
  lo.membership.lease_ms = lease_ms;
  if (so.Has("trace") && so.GetBool("trace")) {
    trace->emplace(ctx.attempt.resume_step, so.GetInt("trace_steps"));
    lo.trace = &**trace;
  }
  return lo;
}

// One row of metrics.jsonl: time, world, learning rate, gradient norm, each branch's
// loss and EMA (null for a branch that has had no targets), throughput and timings.
nlohmann::ordered_json HistoryRow(const StageTraining& t, const StepReport& s,
                                  const std::vector<bool>& ema_set, double samples_per_s) {
  nlohmann::ordered_json row = {{"time_ms", WallMillis()},    {"world", s.world},
                                {"generation", s.generation}, {"skipped", s.skipped},
                                {"lr", s.learning_rate},      {"grad_norm", s.grad_norm}};
  for (size_t b = 0; b < t.branch_names.size() && b < s.branch_loss.size(); ++b) {
    row["loss_" + t.branch_names[b]] = s.branch_loss[b];
    const bool set = b < s.ema.size() && b < ema_set.size() && ema_set[b];
    row["ema_" + t.branch_names[b]] = set ? s.ema[b] : NAN;
  }
  row["samples_per_s"] = samples_per_s;
  row["compute_ms"] = s.compute_ms;
  row["comm_ms"] = s.comm_ms;
  row["comm_wait_ms"] = s.comm_wait_ms;
  row["wait_ms"] = s.wait_ms;
  return row;
}

// The progress report's metrics: a branch's loss and EMA only where they are finite
// and set (never shown as 0).
Metrics ProgressMetrics(const StageTraining& t, const StepReport& s,
                        const std::vector<bool>& ema_set) {
  Metrics m = {{"world", s.world},
               {"lr", s.learning_rate},
               {"compute_ms", s.compute_ms},
               {"comm_ms", s.comm_ms}};
  for (size_t b = 0; b < t.branch_names.size() && b < s.branch_loss.size(); ++b) {
    if (std::isfinite(s.branch_loss[b])) m["loss_" + t.branch_names[b]] = s.branch_loss[b];
    if (b < ema_set.size() && ema_set[b] && std::isfinite(s.ema[b]))
      m["ema_" + t.branch_names[b]] = s.ema[b];
  }
  return m;
}

}  // namespace

void WriteTrace(StageContext& ctx, const StepTrace& trace, const std::string& stage) {
  Expected<std::string> dir = ctx.RankDir();
  Status written = dir.ok() ? trace.Write(*dir + "/trace.json", ctx.attempt.rank) : dir.status();
  if (written.ok()) {
    ctx.reporter->Log(stage + ": trace of " + std::to_string(trace.size()) + " spans in " + *dir +
                      "/trace.json (open it in Perfetto or chrome://tracing)");
  } else {
    ctx.reporter->Log(stage + ": no trace written: " + written.ToString());
  }
}

Expected<StageTrainingResult> RunStageTraining(StageContext& ctx, DataParallelModel* model,
                                               const StageTraining& t, int64_t global_batch) {
  const jobs::StageOptions& so = ctx.options;
  const bool exact = t.arena != nullptr;
  if (exact && t.model_config.empty()) {
    return Status::InvalidArgument(t.name + ": StageTraining::arena without model_config");
  }
  if (!exact && !t.save) {
    return Status::InvalidArgument(t.name + ": StageTraining needs an arena or a save function");
  }
  const int64_t lease_ms = so.GetInt("lease_ms");
  WLA3_ASSIGN_OR_RETURN(std::unique_ptr<collective::Transport> transport,
                        ctx.OpenTransport(lease_ms));
  std::optional<StepTrace> trace;
  const TrainingLoopOptions lo = LoopOptions(ctx, t, global_batch, lease_ms, &trace);
  if (Status s = lo.Validate(); !s.ok()) return s.WithContext(t.name);
  TrainingLoop loop(model, transport.get(), lo);
  if (exact && !ctx.attempt.resume_path.empty()) {
    WLA3_RETURN_IF_ERROR(ResumeExactly(ctx, t, &loop).WithContext(t.name + " resume"));
  } else if (!exact && t.step_offset > 0) {
    TrainingLoopState ls;
    ls.step = std::min(t.step_offset, t.total_steps);
    WLA3_RETURN_IF_ERROR(loop.Resume(ls).WithContext(t.name + " resume"));
  }
  const int64_t first = loop.state().step;
  if (first > t.total_steps) {
    return Status::InvalidArgument(t.name + ": resume step " + std::to_string(first) +
                                   " is past the last step " + std::to_string(t.total_steps));
  }
  auto save = [&](int64_t global_step, const std::string& path, bool resumable) {
    return exact ? SaveExactly(t, loop, global_step, path, resumable) : t.save(global_step, path);
  };
  StageTrainingResult out;
  if (first == t.total_steps) {
    // The last attempt finished training and wrote its final checkpoint, then was lost
    // (a peer died while the ranks were leaving). Nothing is left to train: the loaded
    // parameters are the result; rank 0 writes the final checkpoint again.
    ctx.reporter->Log(t.name + ": " + ctx.attempt.resume_path + " is already at the last step " +
                      std::to_string(first) + "; finishing without training");
    out.result.steps = first;
    out.result.world = ctx.attempt.world;
    out.result.generation = ctx.attempt.generation;
    out.result.param_hash = model->arena().Hash();
    out.result.ema = loop.state().ema;
    out.result.branch_loss.assign(t.branch_names.size(), std::numeric_limits<float>::quiet_NaN());
  } else {
    Status checkpoint_error = Status::Ok();
    // The metric history (rank 0). A file that cannot be written costs the history,
    // not the training: the stage log says so once.
    std::optional<MetricsLog> metrics;
    if (ctx.attempt.rank == 0 && so.GetInt("metrics_every") > 0) {
      Expected<MetricsLog> opened = MetricsLog::Open(ctx.attempt.artifact_dir + "/metrics.jsonl",
                                                     first, so.GetInt("metrics_every"));
      if (opened.ok()) {
        metrics.emplace(std::move(*opened));
      } else {
        ctx.reporter->Log(t.name + ": " + opened.status().ToString() +
                          "; no metric history is written");
      }
    }
    int64_t last_step_ns = MonotonicNanos();
    Expected<TrainingResult> r = loop.Run(
        [&] { return ctx.cancel->cancelled(); },
        [&](const StepReport& s) {
          const int64_t global_step = s.step + 1;
          if (out.first_loss.empty()) out.first_loss = s.branch_loss;
          const int64_t now_ns = MonotonicNanos();
          const bool last = global_step == t.total_steps;
          // A branch that has never had targets has no EMA yet: null in the history, left
          // out of the progress report (not shown as 0).
          const std::vector<bool> ema_set = loop.state().ema_valid;
          if (metrics && metrics->Due(global_step, last)) {
            const double samples_per_s =
                now_ns > last_step_ns ? double(global_batch) * 1e9 / double(now_ns - last_step_ns)
                                      : NAN;
            const nlohmann::ordered_json row = HistoryRow(t, s, ema_set, samples_per_s);
            Status written = metrics->Append(global_step, row, last);
            if (!written.ok()) {
              ctx.reporter->Log(t.name + ": " + written.ToString() +
                                "; the metric history stops here");
              metrics.reset();
            }
          }
          last_step_ns = now_ns;
          ctx.reporter->Progress(global_step, t.total_steps, ProgressMetrics(t, s, ema_set));
          if (ctx.attempt.rank == 0 && global_step < t.total_steps &&
              ctx.CheckpointDue(global_step, std::max<int64_t>(t.total_steps / 4, 1))) {
            Expected<std::string> dir = ctx.CheckpointPath(global_step);
            if (!dir.ok()) {
              checkpoint_error = dir.status();
              return;
            }
            const std::string path = *dir + "/" + t.name + ".ckpt";
            Status st = save(global_step, path, true);
            if (st.ok()) {
              ctx.reporter->Checkpoint(global_step, path);
            } else {
              checkpoint_error = st;
            }
          }
        });
    // The timeline also of a failed attempt: it may show why.
    if (trace) WriteTrace(ctx, *trace, t.name);
    if (!r.ok())
      return r.status().WithContext(t.name + " rank " + std::to_string(ctx.attempt.rank));
    WLA3_RETURN_IF_ERROR(checkpoint_error.WithContext(t.name + " checkpoint"));
    out.result = *r;
  }
  out.final_checkpoint = ctx.attempt.artifact_dir + "/" + t.name + ".ckpt";
  if (ctx.attempt.rank == 0) {
    std::error_code ec;
    std::filesystem::create_directories(ctx.attempt.artifact_dir, ec);
    WLA3_RETURN_IF_ERROR(
        save(t.total_steps, out.final_checkpoint, false).WithContext(t.name + " final checkpoint"));
    ctx.reporter->Checkpoint(t.total_steps, out.final_checkpoint);
  }
  return out;
}

}  // namespace wla3::stages
