// The robot side of the action-chunk protocol, without DDS: checking a received chunk,
// and the queue of future actions that overlapping chunks are blended into.
//
//   ChunkLimits limits{.dim = 16, .low = sim.Low(), .high = sim.High()};
//   ChunkView view{...fields of the received ActionChunk...};
//   Expected<Chunk> chunk = CheckChunk(view, limits);          // or a ChunkReject
//   auto blend = MakeBlendRule("average");
//   ActionQueue queue(16, std::move(*blend));
//   queue.Push(*chunk, current_step);
//   if (queue.NeedsRefill(current_step, 0.5)) ...publish an observation...
//   std::optional<std::vector<double>> a = queue.Pop(current_step);
//
// Steps are control steps of the episode: row i of a chunk answering the observation of
// step s is the action for step s + i. Rows for steps the robot already executed are
// dropped when the chunk is pushed (the robot moved on while the policy was thinking).
//
// Pure and single-threaded: no clocks (callers pass ages), no DDS, no simulator.
#pragma once

#include <array>
#include <cstdint>
#include <deque>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::g1sim {

constexpr int kChunkHorizonMax = 30;  // rows of ActionChunk::actions
constexpr int kChunkDimMax = 32;      // columns (the 32-D action interface)

// Why a chunk was not executed. Every reason is counted by the client.
enum class ChunkReject : uint8_t {
  kMalformed = 0,       // horizon 0 or > 30, action_dim not the robot's, mask not marking
                        // exactly the robot's coordinates, wrong version
  kNonFinite = 1,       // a NaN or Inf in a valid action entry
  kOutOfLimits = 2,     // a valid action outside the joint/gripper limits
  kLate = 3,            // older than the chunk deadline (measured from its observation)
  kOldObservation = 4,  // answers an observation no newer than one already executed
  kJump = 5,            // a joint moves further than the robot allows: between two rows,
                        // or from the current state to the row it would execute next
  kUntrusted = 6,       // written by a participant other than the trusted policy service
};
constexpr int kNumChunkRejects = 7;
std::string_view ChunkRejectName(ChunkReject r);  // "malformed", "non_finite", ...

// The fields of a received chunk that the robot checks; the arrays are the IDL's
// actions[30][32] and valid[30][32].
struct ChunkView {
  uint32_t version = 1;
  uint64_t seq = 0;
  uint64_t obs_seq = 0;
  uint32_t obs_step = 0;
  int horizon = 0;
  int action_dim = 0;
  const std::array<std::array<float, kChunkDimMax>, kChunkHorizonMax>* actions = nullptr;
  const std::array<std::array<bool, kChunkDimMax>, kChunkHorizonMax>* valid = nullptr;
};

struct ChunkLimits {
  int dim = 16;                   // the robot's native action dimension (the leading coordinates)
  std::vector<double> low, high;  // per coordinate, size dim
  double tolerance = 1e-3;        // allowed excess beyond a limit. Default: 1e-3
  // The robot's own jump bounds, on the leading joint_dims coordinates (the joints; not
  // the grippers): the largest change of a joint between consecutive rows, and from the
  // current state to the row executed next (CheckJumpFrom), in rad. They repeat, on the
  // robot, checks a policy service makes before it publishes, so that neither a broken
  // service nor a participant posing as one can swing an arm. REQUIRES: > 0.
  // Default: no joints, infinite bounds.
  int joint_dims = 0;
  double max_step_jump = std::numeric_limits<double>::infinity();
  double max_jump = std::numeric_limits<double>::infinity();
  Status Validate() const;
};

// A checked chunk: `horizon` rows of `dim` actions, row i for step first_step + i.
struct Chunk {
  uint64_t seq = 0;
  uint64_t obs_seq = 0;
  int64_t first_step = 0;
  int horizon = 0;
  int dim = 0;
  std::vector<double> actions;  // (horizon, dim), row-major
  const double* Row(int i) const { return actions.data() + static_cast<size_t>(i) * dim; }
};

// Checks shape, mask, finiteness, limits and the jumps between rows. Never reads outside
// the arrays whatever horizon and action_dim say. Errors: the reason (kMalformed,
// kNonFinite, kOutOfLimits, kJump).
struct ChunkCheck {
  std::optional<Chunk> chunk;
  ChunkReject reason = ChunkReject::kMalformed;
  std::string detail;  // what was wrong, for logs
};
ChunkCheck CheckChunk(const ChunkView& view, const ChunkLimits& limits);

// Whether executing `chunk` from `step` on, at joint positions `state` (limits.dim
// entries), starts within limits.max_jump: the row for `step` (the chunk's first row if
// it starts later) against the state. nullopt when it does (or when no row is left for
// `step`); otherwise what jumped, for logs (the reason is kJump).
std::optional<std::string> CheckJumpFrom(const Chunk& chunk, int64_t step, const double* state,
                                         const ChunkLimits& limits);

// How a new chunk's action for a step combines with the one already queued for it.
class BlendRule {
 public:
  virtual ~BlendRule() = default;
  // `queued` holds the queued action (updated in place); `incoming` the new chunk's.
  // `overlap_index` counts the overlapping steps of this push from 0 (the step about to
  // execute) upwards.
  virtual void Blend(int dim, int overlap_index, const double* incoming, double* queued) const = 0;
  virtual std::string_view name() const = 0;
};

// Latest-only: the new chunk replaces everything queued.
class LatestBlend : public BlendRule {
 public:
  void Blend(int dim, int overlap_index, const double* incoming, double* queued) const override;
  std::string_view name() const override { return "latest"; }
};

// Weighted average: queued = (1 - w) * queued + w * incoming, with w = weight_new.
// Default 0.5 (the mean of the two chunks). REQUIRES: 0 < weight_new <= 1.
class AverageBlend : public BlendRule {
 public:
  explicit AverageBlend(double weight_new = 0.5) : w_(weight_new) {}
  void Blend(int dim, int overlap_index, const double* incoming, double* queued) const override;
  std::string_view name() const override { return "average"; }

 private:
  double w_;
};

// "latest" or "average"; anything else: InvalidArgument listing the valid names.
Expected<std::unique_ptr<BlendRule>> MakeBlendRule(std::string_view name);

class ActionQueue {
 public:
  ActionQueue(int dim, std::unique_ptr<BlendRule> blend);

  // Merges `chunk` into the queue given that the robot is about to execute step
  // `current_step`: rows before it are dropped, rows over queued steps are blended,
  // later rows appended. Returns the number of rows that were used (0: the whole chunk
  // was in the past). Queued steps beyond the new chunk's end are kept.
  int Push(const Chunk& chunk, int64_t current_step);

  // The action for `step`, removing it and everything before it. nullopt when nothing
  // is queued for `step` (the queue ran dry).
  std::optional<std::vector<double>> Pop(int64_t step);

  // Queued actions for `step` and later.
  int Remaining(int64_t step) const;
  // True when nothing, or fewer than refill × chunk_length actions, remain for `step`
  // onwards, where chunk_length is the horizon of the last pushed chunk (30 before any).
  // With refill 0 the robot asks only once the queue is empty.
  bool NeedsRefill(int64_t step, double refill) const;
  void Clear();

  int chunk_length() const { return chunk_length_; }
  const BlendRule& blend() const { return *blend_; }

 private:
  int dim_;
  std::unique_ptr<BlendRule> blend_;
  int64_t first_step_ = 0;                 // step of queue_.front()
  std::deque<std::vector<double>> queue_;  // consecutive steps from first_step_
  int chunk_length_ = kChunkHorizonMax;
};

// Per-client bookkeeping of which chunks may still be executed: drops chunks that are
// late or answer an observation no newer than the last accepted one.
class ChunkGate {
 public:
  explicit ChunkGate(int64_t deadline_ms) : deadline_ms_(deadline_ms) {}
  // kOk (nullopt) or why the chunk must be dropped. `age_ms` is now minus the stamp of
  // the observation the chunk answers.
  std::optional<ChunkReject> Admit(uint64_t obs_seq, int64_t age_ms) const;
  // Records that a chunk answering `obs_seq` was executed (pushed).
  void Accepted(uint64_t obs_seq);
  void Reset() { have_ = false, last_obs_seq_ = 0; }

 private:
  int64_t deadline_ms_;
  bool have_ = false;
  uint64_t last_obs_seq_ = 0;
};

}  // namespace wla3::g1sim
