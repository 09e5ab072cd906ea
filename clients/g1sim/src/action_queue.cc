#include "wla3/g1sim/action_queue.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <utility>

#include "wla3/common/check.h"

namespace wla3::g1sim {

std::string_view ChunkRejectName(ChunkReject r) {
  switch (r) {
    case ChunkReject::kMalformed:
      return "malformed";
    case ChunkReject::kNonFinite:
      return "non_finite";
    case ChunkReject::kOutOfLimits:
      return "out_of_limits";
    case ChunkReject::kLate:
      return "late";
    case ChunkReject::kOldObservation:
      return "old_observation";
    case ChunkReject::kJump:
      return "jump";
    case ChunkReject::kUntrusted:
      return "untrusted";
  }
  return "unknown";
}

Status ChunkLimits::Validate() const {
  if (dim < 1 || dim > kChunkDimMax)
    return Status::InvalidArgument("ChunkLimits: dim must be within 1..32");
  if (static_cast<int>(low.size()) != dim || static_cast<int>(high.size()) != dim)
    return Status::InvalidArgument("ChunkLimits: low and high must have dim entries");
  for (int i = 0; i < dim; ++i)
    if (!(low[i] <= high[i])) return Status::InvalidArgument("ChunkLimits: low > high");
  if (!(tolerance >= 0)) return Status::InvalidArgument("ChunkLimits: tolerance must be >= 0");
  if (joint_dims < 0 || joint_dims > dim)
    return Status::InvalidArgument("ChunkLimits: joint_dims must be within 0..dim");
  if (!(max_step_jump > 0) || !(max_jump > 0))
    return Status::InvalidArgument("ChunkLimits: max_step_jump and max_jump must be > 0");
  return Status::Ok();
}

ChunkCheck CheckChunk(const ChunkView& v, const ChunkLimits& limits) {
  ChunkCheck out;
  auto reject = [&](ChunkReject r, const std::string& why) {
    out.reason = r;
    out.detail = why;
    return out;
  };
  if (v.actions == nullptr || v.valid == nullptr)
    return reject(ChunkReject::kMalformed, "no action arrays");
  if (v.version != 1)
    return reject(ChunkReject::kMalformed, "version " + std::to_string(v.version) + " (want 1)");
  if (v.horizon < 1 || v.horizon > kChunkHorizonMax)
    return reject(ChunkReject::kMalformed,
                  "horizon " + std::to_string(v.horizon) + " outside 1..30");
  if (v.action_dim != limits.dim)
    return reject(ChunkReject::kMalformed, "action_dim " + std::to_string(v.action_dim) +
                                               " (this robot takes " + std::to_string(limits.dim) +
                                               ")");
  const auto& act = *v.actions;
  const auto& valid = *v.valid;
  for (int i = 0; i < v.horizon; ++i)
    for (int j = 0; j < kChunkDimMax; ++j)
      if (valid[i][j] != (j < limits.dim)) {
        std::ostringstream why;
        why << "valid mask at step " << i << " coordinate " << j << " is " << valid[i][j]
            << " (the robot's coordinates are 0.." << limits.dim - 1 << ")";
        return reject(ChunkReject::kMalformed, why.str());
      }
  for (int i = 0; i < v.horizon; ++i)
    for (int j = 0; j < limits.dim; ++j)
      if (!std::isfinite(act[i][j])) {
        std::ostringstream why;
        why << "action " << act[i][j] << " at step " << i << " coordinate " << j;
        return reject(ChunkReject::kNonFinite, why.str());
      }
  for (int i = 0; i < v.horizon; ++i)
    for (int j = 0; j < limits.dim; ++j) {
      const double a = act[i][j];
      if (a < limits.low[j] - limits.tolerance || a > limits.high[j] + limits.tolerance) {
        std::ostringstream why;
        why << "action " << a << " at step " << i << " coordinate " << j << " outside ["
            << limits.low[j] << ", " << limits.high[j] << "]";
        return reject(ChunkReject::kOutOfLimits, why.str());
      }
    }
  for (int i = 1; i < v.horizon; ++i)
    for (int j = 0; j < limits.joint_dims; ++j) {
      const double d = std::fabs(static_cast<double>(act[i][j]) - act[i - 1][j]);
      if (d > limits.max_step_jump) {
        std::ostringstream why;
        why << "joint " << j << " moves " << d << " rad between steps " << i - 1 << " and " << i
            << " (this robot allows " << limits.max_step_jump << ")";
        return reject(ChunkReject::kJump, why.str());
      }
    }
  Chunk c;
  c.seq = v.seq;
  c.obs_seq = v.obs_seq;
  c.first_step = v.obs_step;
  c.horizon = v.horizon;
  c.dim = limits.dim;
  c.actions.resize(static_cast<size_t>(c.horizon) * c.dim);
  for (int i = 0; i < v.horizon; ++i)
    for (int j = 0; j < limits.dim; ++j) c.actions[static_cast<size_t>(i) * c.dim + j] = act[i][j];
  out.chunk = std::move(c);
  return out;
}

std::optional<std::string> CheckJumpFrom(const Chunk& chunk, int64_t step, const double* state,
                                         const ChunkLimits& limits) {
  const int64_t row = std::max<int64_t>(0, step - chunk.first_step);
  if (row >= chunk.horizon) return std::nullopt;
  const double* next = chunk.Row(static_cast<int>(row));
  for (int j = 0; j < limits.joint_dims && j < chunk.dim; ++j) {
    const double d = std::fabs(next[j] - state[j]);
    if (d > limits.max_jump) {
      std::ostringstream why;
      why << "joint " << j << " would move " << d << " rad from its state " << state[j]
          << " at step " << step << " (this robot allows " << limits.max_jump << ")";
      return why.str();
    }
  }
  return std::nullopt;
}

void LatestBlend::Blend(int dim, int, const double* incoming, double* queued) const {
  for (int j = 0; j < dim; ++j) queued[j] = incoming[j];
}

void AverageBlend::Blend(int dim, int, const double* incoming, double* queued) const {
  for (int j = 0; j < dim; ++j) queued[j] = (1 - w_) * queued[j] + w_ * incoming[j];
}

Expected<std::unique_ptr<BlendRule>> MakeBlendRule(std::string_view name) {
  if (name == "latest") return std::unique_ptr<BlendRule>(new LatestBlend());
  if (name == "average") return std::unique_ptr<BlendRule>(new AverageBlend());
  return Status::InvalidArgument("unknown blend rule '" + std::string(name) +
                                 "'; valid blend rules: latest, average");
}

ActionQueue::ActionQueue(int dim, std::unique_ptr<BlendRule> blend)
    : dim_(dim), blend_(std::move(blend)) {
  WLA3_CHECK(dim_ >= 1 && dim_ <= kChunkDimMax);
  WLA3_CHECK(blend_ != nullptr);
}

int ActionQueue::Push(const Chunk& chunk, int64_t current_step) {
  WLA3_CHECK_EQ(chunk.dim, dim_);
  WLA3_CHECK_EQ(static_cast<size_t>(chunk.horizon) * chunk.dim, chunk.actions.size());
  chunk_length_ = chunk.horizon;
  // Forget what is queued for steps already executed.
  while (!queue_.empty() && first_step_ < current_step) {
    queue_.pop_front();
    ++first_step_;
  }
  if (queue_.empty()) first_step_ = current_step;
  int used = 0, overlap = 0;
  for (int i = 0; i < chunk.horizon; ++i) {
    const int64_t step = chunk.first_step + i;
    if (step < current_step) continue;
    const double* row = chunk.Row(i);
    const int64_t k = step - first_step_;
    if (k < static_cast<int64_t>(queue_.size())) {
      blend_->Blend(dim_, overlap++, row, queue_[k].data());
    } else {
      // Only contiguous steps are queued: a chunk that starts after the queue's end
      // (it claims a future observation) leaves a gap that is not filled.
      if (k > static_cast<int64_t>(queue_.size())) break;
      queue_.emplace_back(row, row + dim_);
    }
    ++used;
  }
  return used;
}

std::optional<std::vector<double>> ActionQueue::Pop(int64_t step) {
  while (!queue_.empty() && first_step_ < step) {
    queue_.pop_front();
    ++first_step_;
  }
  if (queue_.empty() || first_step_ != step) return std::nullopt;
  std::vector<double> a = std::move(queue_.front());
  queue_.pop_front();
  ++first_step_;
  return a;
}

int ActionQueue::Remaining(int64_t step) const {
  const int64_t end = first_step_ + static_cast<int64_t>(queue_.size());
  if (step >= end) return 0;
  if (step < first_step_) return static_cast<int>(end - first_step_);
  return static_cast<int>(end - step);
}

bool ActionQueue::NeedsRefill(int64_t step, double refill) const {
  const int left = Remaining(step);
  return left == 0 || left < refill * chunk_length_;
}

void ActionQueue::Clear() {
  queue_.clear();
  first_step_ = 0;
  chunk_length_ = kChunkHorizonMax;
}

std::optional<ChunkReject> ChunkGate::Admit(uint64_t obs_seq, int64_t age_ms) const {
  if (have_ && obs_seq <= last_obs_seq_) return ChunkReject::kOldObservation;
  if (age_ms > deadline_ms_) return ChunkReject::kLate;
  return std::nullopt;
}

void ChunkGate::Accepted(uint64_t obs_seq) {
  have_ = true;
  last_obs_seq_ = obs_seq;
}

}  // namespace wla3::g1sim
