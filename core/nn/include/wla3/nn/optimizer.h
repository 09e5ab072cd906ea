// AdamW with decoupled weight decay over a ParameterArena's flat buffers, global-norm
// gradient clipping, a NaN/Inf guard, the warmup + cosine learning-rate schedule, and an
// exponential moving average of the parameters.
//
//   AdamW opt(arena, {.weight_decay = 0.05f, .max_grad_norm = 1.0f});
//   WarmupCosineSchedule lr({.peak_lr = 3e-4f, .warmup_steps = 1000, .total_steps = 1e5});
//   ... backward, allreduce(arena.grads()) ...
//   StepResult r = opt.Step(lr.At(opt.step()));
//   if (!r.applied) log "skipped step: non-finite gradient";
//
// One update is one pass over the flat buffers (frozen ranges skipped), like llm.c's.
// Thread-safety: none; one optimiser per arena, used from one thread (it may use the
// intra-op OpenMP team internally).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/nn/parameter_arena.h"

namespace wla3::nn {

struct AdamWOptions {
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
  // Decoupled: p -= lr * weight_decay * p, for parameters with ParamInfo::decay.
  float weight_decay = 0.01f;
  // Clip the gradient to this global L2 norm (over all non-frozen parameters) before
  // the update; <= 0 disables clipping. Default: 0 (off).
  float max_grad_norm = 0.0f;
  // Returns false and names the violated constraint in *error.
  bool IsValid(std::string* error) const;
};

struct StepResult {
  bool applied = false;     // false: a gradient was NaN/Inf and nothing changed
  double grad_norm = 0.0;   // global L2 norm before clipping (NaN/Inf when skipped)
  float clip_scale = 1.0f;  // factor applied to the gradients (1 when not clipped)
  float lr = 0.0f;
};

class AdamW {
 public:
  // The arena must outlive the optimiser; its layout must not change afterwards.
  // REQUIRES: options.IsValid().
  AdamW(ParameterArena& arena, const AdamWOptions& options);

  // Checks every gradient for NaN/Inf first: a bad step changes nothing and counts in
  // skipped_steps(). Otherwise clips, updates the moments and the parameters, and
  // increments step(). Gradients are left as they are (callers zero them).
  StepResult Step(float lr);

  // Applied updates so far (the bias-correction step t).
  int64_t step() const { return step_; }
  int64_t skipped_steps() const { return skipped_steps_; }
  const AdamWOptions& options() const { return options_; }

  // Moments in the arena's layout (arena.size() floats each), for checkpoints.
  const std::vector<float>& m() const { return m_; }
  const std::vector<float>& v() const { return v_; }
  // Restores the state saved by a checkpoint. REQUIRES: sizes equal arena.size().
  void RestoreState(std::vector<float> m, std::vector<float> v, int64_t step,
                    int64_t skipped_steps);

 private:
  ParameterArena* arena_;
  AdamWOptions options_;
  std::vector<float> m_, v_;
  int64_t step_ = 0;
  int64_t skipped_steps_ = 0;
};

// Global L2 norm of the gradients of non-frozen parameters (double accumulation).
double GradNorm(const ParameterArena& arena);
// True when every gradient of a non-frozen parameter is finite.
bool GradsFinite(const ParameterArena& arena);

struct WarmupCosineOptions {
  float peak_lr = 1e-3f;
  float min_lr = 0.0f;
  int64_t warmup_steps = 0;  // linear from peak_lr/warmup_steps up to peak_lr
  int64_t total_steps = 1;   // cosine from peak_lr at warmup end to min_lr here
  bool IsValid(std::string* error) const;
};

class WarmupCosineSchedule {
 public:
  // REQUIRES: options.IsValid().
  explicit WarmupCosineSchedule(const WarmupCosineOptions& options);
  // Learning rate for the update with zero-based index `step`; min_lr after total_steps.
  float At(int64_t step) const;

 private:
  WarmupCosineOptions options_;
};

// Exponential moving average of the parameters: ema = decay * ema + (1 - decay) * p.
class ParamEma {
 public:
  // Starts equal to the arena's current parameters. REQUIRES: 0 <= decay < 1.
  ParamEma(const ParameterArena& arena, float decay);
  void Update();
  // Writes the averaged values into the arena (e.g. before evaluation or export).
  void CopyTo(ParameterArena& arena) const;
  const std::vector<float>& values() const { return values_; }
  float decay() const { return decay_; }
  // REQUIRES: values.size() == the arena's size().
  void RestoreValues(std::vector<float> values);

 private:
  const ParameterArena* arena_;
  float decay_;
  std::vector<float> values_;
};

}  // namespace wla3::nn
