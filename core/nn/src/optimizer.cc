#include "wla3/nn/optimizer.h"

#include <cmath>
#include <sstream>

#include "wla3/common/check.h"

namespace wla3::nn {
namespace {

// Runs fn(begin, end) over the [offset, offset + size) range of every non-frozen
// parameter, splitting large ranges over the OpenMP team.
template <typename Fn>
void ForTrainable(const ParameterArena& arena, Fn&& fn) {
  for (const ParamInfo& p : arena.params()) {
    if (p.frozen) continue;
    const int64_t begin = int64_t(p.offset), size = int64_t(p.size);
    if (size < (1 << 15)) {
      fn(p, begin, begin + size);
      continue;
    }
#pragma omp parallel for schedule(static)
    for (int64_t c = 0; c < 8; ++c) fn(p, begin + size * c / 8, begin + size * (c + 1) / 8);
  }
}

}  // namespace

bool AdamWOptions::IsValid(std::string* error) const {
  std::ostringstream e;
  if (!(beta1 >= 0.0f && beta1 < 1.0f))
    e << "Violated constraint: AdamWOptions::beta1 in [0, 1)";
  else if (!(beta2 >= 0.0f && beta2 < 1.0f))
    e << "Violated constraint: AdamWOptions::beta2 in [0, 1)";
  else if (!(eps > 0.0f))
    e << "Violated constraint: AdamWOptions::eps > 0";
  else if (!(weight_decay >= 0.0f))
    e << "Violated constraint: AdamWOptions::weight_decay >= 0";
  else if (!std::isfinite(max_grad_norm))
    e << "Violated constraint: AdamWOptions::max_grad_norm is finite";
  if (error != nullptr) *error = e.str();
  return e.str().empty();
}

double GradNorm(const ParameterArena& arena) {
  double total = 0.0;
  // Sequential over elements in layout order: the norm is identical on every rank.
  for (const ParamInfo& p : arena.params()) {
    if (p.frozen) continue;
    const float* g = arena.grads() + p.offset;
    double s = 0.0;
    for (size_t i = 0; i < p.size; ++i) s += double(g[i]) * double(g[i]);
    total += s;
  }
  return std::sqrt(total);
}

bool GradsFinite(const ParameterArena& arena) {
  for (const ParamInfo& p : arena.params()) {
    if (p.frozen) continue;
    const float* g = arena.grads() + p.offset;
    float acc = 0.0f;
    // NaN or Inf anywhere makes g*0 NaN, so one multiply-add per element suffices.
    for (size_t i = 0; i < p.size; ++i) acc += g[i] * 0.0f;
    if (acc != 0.0f) return false;
  }
  return true;
}

AdamW::AdamW(ParameterArena& arena, const AdamWOptions& options)
    : arena_(&arena), options_(options), m_(arena.size(), 0.0f), v_(arena.size(), 0.0f) {
  std::string error;
  WLA3_CHECK(options.IsValid(&error)) << error;
}

StepResult AdamW::Step(float lr) {
  StepResult r;
  r.lr = lr;
  WLA3_CHECK_EQ(m_.size(), arena_->size()) << "arena layout changed under the optimiser";
  if (!GradsFinite(*arena_)) {
    r.applied = false;
    r.grad_norm = std::nan("");
    ++skipped_steps_;
    return r;
  }
  r.grad_norm = GradNorm(*arena_);
  if (options_.max_grad_norm > 0.0f && r.grad_norm > options_.max_grad_norm) {
    r.clip_scale = float(options_.max_grad_norm / (r.grad_norm + 1e-6));
  }
  ++step_;
  const float b1 = options_.beta1, b2 = options_.beta2, eps = options_.eps;
  const float bc1 = 1.0f - std::pow(b1, float(step_));
  const float bc2_sqrt = std::sqrt(1.0f - std::pow(b2, float(step_)));
  const float step_size = lr / bc1;
  const float clip = r.clip_scale;
  float* p = arena_->data();
  const float* g = arena_->grads();
  float* m = m_.data();
  float* v = v_.data();
  // torch.optim.AdamW's update order: decay, moments, then the bias-corrected step.
  ForTrainable(*arena_, [&](const ParamInfo& info, int64_t s, int64_t e) {
    const float decay = info.decay ? 1.0f - lr * options_.weight_decay : 1.0f;
    for (int64_t i = s; i < e; ++i) {
      const float gi = g[i] * clip;
      m[i] = b1 * m[i] + (1.0f - b1) * gi;
      v[i] = b2 * v[i] + (1.0f - b2) * gi * gi;
      p[i] = p[i] * decay - step_size * m[i] / (std::sqrt(v[i]) / bc2_sqrt + eps);
    }
  });
  r.applied = true;
  return r;
}

void AdamW::RestoreState(std::vector<float> m, std::vector<float> v, int64_t step,
                         int64_t skipped_steps) {
  WLA3_CHECK(m.size() == arena_->size() && v.size() == arena_->size())
      << "optimiser state size " << m.size() << " vs arena " << arena_->size();
  m_ = std::move(m);
  v_ = std::move(v);
  step_ = step;
  skipped_steps_ = skipped_steps;
}

bool WarmupCosineOptions::IsValid(std::string* error) const {
  std::ostringstream e;
  if (!(peak_lr > 0.0f))
    e << "Violated constraint: WarmupCosineOptions::peak_lr > 0";
  else if (!(min_lr >= 0.0f && min_lr <= peak_lr))
    e << "Violated constraint: WarmupCosineOptions::min_lr in [0, peak_lr]";
  else if (warmup_steps < 0)
    e << "Violated constraint: WarmupCosineOptions::warmup_steps >= 0";
  else if (total_steps < warmup_steps || total_steps < 1)
    e << "Violated constraint: WarmupCosineOptions::total_steps >= max(warmup_steps, 1)";
  if (error != nullptr) *error = e.str();
  return e.str().empty();
}

WarmupCosineSchedule::WarmupCosineSchedule(const WarmupCosineOptions& options) : options_(options) {
  std::string error;
  WLA3_CHECK(options.IsValid(&error)) << error;
}

float WarmupCosineSchedule::At(int64_t step) const {
  const auto& o = options_;
  if (step < o.warmup_steps) return o.peak_lr * float(step + 1) / float(o.warmup_steps);
  if (step >= o.total_steps) return o.min_lr;
  const int64_t span = o.total_steps - o.warmup_steps;
  if (span == 0) return o.min_lr;
  const double progress = double(step - o.warmup_steps) / double(span);
  return float(o.min_lr + 0.5 * (o.peak_lr - o.min_lr) * (1.0 + std::cos(M_PI * progress)));
}

ParamEma::ParamEma(const ParameterArena& arena, float decay)
    : arena_(&arena), decay_(decay), values_(arena.data(), arena.data() + arena.size()) {
  WLA3_CHECK(decay >= 0.0f && decay < 1.0f) << "EMA decay " << decay << " not in [0, 1)";
}

void ParamEma::Update() {
  WLA3_CHECK_EQ(values_.size(), arena_->size());
  const float* p = arena_->data();
  const float d = decay_;
  float* e = values_.data();
  const int64_t n = int64_t(values_.size());
#pragma omp parallel for schedule(static) if (n > (1 << 16))
  for (int64_t i = 0; i < n; ++i) e[i] = d * e[i] + (1.0f - d) * p[i];
}

void ParamEma::CopyTo(ParameterArena& arena) const {
  WLA3_CHECK_EQ(values_.size(), arena.size());
  std::copy(values_.begin(), values_.end(), arena.data());
}

void ParamEma::RestoreValues(std::vector<float> values) {
  WLA3_CHECK_EQ(values.size(), arena_->size());
  values_ = std::move(values);
}

}  // namespace wla3::nn
