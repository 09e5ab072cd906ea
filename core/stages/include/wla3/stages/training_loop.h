// The data-parallel training loop every training stage uses (DESIGN.md §5).
//
// Per step s, on every rank of the current generation:
//   1. The global batch of s is a pure function of (seed, s): sample k of B is chosen by
//      the model's dataset; this rank takes samples [rank*B/W, (rank+1)*B/W), and every
//      random draw of sample k is seeded by (seed, s, k) (SampleSeed). So W ranks on
//      B/W samples each compute what 1 rank computes on B, up to float round-off.
//   2. Forward: the model returns, per loss branch b, the local mask count D_b (the
//      denominator) and the local numerator N_b (sum of masked per-element losses).
//   3. One small allreduce of [D, N, admit] gives the global sums, so masked losses are
//      ratios of global sums: L_b = N_b / D_b. The per-branch EMA normaliser
//      m_b <- rho m_b + (1 - rho) L_b (paper appendix; first value m_b = L_b) is updated
//      from the global L_b, so every rank holds the same m_b.
//   4. Backward of sum_b lambda_b N_b / (D_b s_b), s_b = sg(m_b) for a normalised branch
//      and 1 for a plain one (branch_normalise): after the bucketed allreduce of gradient
//      sums, every rank holds the gradient of L = sum_b lambda_b L_b / s_b. m_b is tracked
//      and reported for every branch, normalised or not. With overlap, a bucket is sent
//      on the loop's exchange thread as soon as the tape reports every parameter in it
//      final, while backward goes on (buckets last to first, the same on every rank;
//      collective/overlapped_allreduce.h); the step waits for all of them here. Same
//      buckets, same reduction: the same bits as without overlap.
//   5. NaN/Inf anywhere in the reduced gradient (identical bits on every rank) skips the
//      step on every rank: no parameter, moment or EMA change; the batch is consumed.
//      More than max_skipped_steps in a row fail the run as diverged.
//   6. AdamW step; the state is committed in memory (params, moments, EMA, step).
//   7. Every hash_every steps the parameter hashes of all ranks are compared; a mismatch
//      fails the job with both hashes named.
// Membership (collective/membership.h): a lost peer (lease), a stalled collective or a
// peer in a newer generation makes the survivors roll back to their last commit and form
// the next generation (if at least min_world remain); the member with the most committed
// progress then broadcasts its state to all (newcomers included) and training goes on
// from that step. Joiners are admitted at a step boundary decided by rank 0. The global
// batch does not depend on the world size, so neither learning rate nor batch changes
// when the world changes (docs/collective.md).
// Resumption: parameters, optimizer() and state() (TrainingLoopState) are everything a
// checkpoint needs; a loop given them back through Resume() continues bitwise as the
// uninterrupted run would (same batches, moments, bias-correction step and EMA).
//
// Thread-safety: one thread runs a TrainingLoop; with overlap the loop runs the gradient
// exchange on a thread of its own, which owns the communicator only between the start
// of Backward and the end of the exchange. Nothing is allocated per step by the loop
// itself (the model's forward/backward allocate through the tensor pool).
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "wla3/collective/allreduce.h"
#include "wla3/collective/broadcast.h"
#include "wla3/collective/communicator.h"
#include "wla3/collective/membership.h"
#include "wla3/common/status.h"
#include "wla3/nn/optimizer.h"
#include "wla3/nn/parameter_arena.h"
#include "wla3/stages/step_trace.h"

namespace wla3::stages {

// Seed of every random draw of global sample `index` at `step`.
uint64_t SampleSeed(uint64_t seed, int64_t step, int64_t index);

// What a model exposes to the loop. Implemented by each training stage's model.
class DataParallelModel {
 public:
  virtual ~DataParallelModel() = default;
  virtual nn::ParameterArena& arena() = 0;
  virtual int num_branches() const = 0;
  // Runs the forward pass on global samples [begin, end) of the batch of `step` (end -
  // begin may be 0) and keeps what Backward needs. Writes per branch the local mask
  // count counts[b] and the local loss numerator numerators[b].
  virtual void Forward(int64_t step, int64_t begin, int64_t end, float* counts,
                       float* numerators) = 0;
  // Accumulates into arena().grads() the gradient of sum_b weights[b] * N_b of the last
  // Forward. With overlap (TrainingLoopOptions::overlap), a tape constructed during
  // Forward binds the loop's tensor::LeafWatch and reports each parameter's gradient
  // final during its backward pass, and the loop may send it at once: Backward must
  // then write parameter gradients only through that tape's backward pass. A model that
  // writes gradients without a tape needs nothing: the exchange starts when it returns.
  virtual void Backward(const float* weights) = 0;
};

// Whether the gradient exchange overlaps the backward pass (TrainingLoopOptions::overlap).
enum class ExchangeOverlap {
  kAuto,  // overlap between hosts (transport does not share memory), not on one host
  kOff,   // allreduce the whole gradient after Backward returns
  kOn,    // send each bucket as soon as its parameters' gradients are final
};

// "auto", "on", "off" (the stage option overlap_exchange; the schema admits no other).
ExchangeOverlap ParseExchangeOverlap(const std::string& text);

// How the learning rate moves over a stage (TrainingLoopOptions::schedule).
enum class LearningRateSchedule {
  kConstant,  // learning_rate throughout
  kCosine,    // linear warm-up, then cosine annealing to min_learning_rate
};
// "constant", "cosine" (the stage option lr_schedule; the schema admits no other).
LearningRateSchedule ParseLearningRateSchedule(const std::string& text);

struct TrainingLoopOptions {
  // Steps to train (global batches), counting those done before a Resume: Run trains
  // steps [state().step, steps). REQUIRES: >= 1.
  int64_t steps = 50;
  // Samples per global batch, split over the ranks. REQUIRES: >= 1.
  int64_t global_batch = 64;
  // lambda_b per branch; empty means 1 for every branch. REQUIRES: empty or one per
  // branch.
  std::vector<float> branch_weights;
  // EMA factor rho of the loss normalisers. REQUIRES: 0 <= ema_rho < 1. Default: 0.99.
  float ema_rho = 0.99f;
  // Normalise branch losses by their EMA (the paper's scheme); false: plain sum of
  // lambda_b L_b (EMA still tracked). Applies to every branch unless branch_normalise
  // is given. Default: true.
  bool normalise = true;
  // Per branch: true divides L_b by sg(m_b), false lets lambda_b L_b in plain (gpm_mid's
  // L_sem). Empty: `normalise` for every branch. REQUIRES: empty or one per branch.
  std::vector<bool> branch_normalise;
  // Peak AdamW learning rate: the rate of every update with kConstant, the rate after
  // warm-up with kCosine. REQUIRES: > 0.
  float learning_rate = 1e-3f;
  // kCosine: linear warm-up over warmup_steps, then a cosine from learning_rate down to
  // min_learning_rate at `steps` (nn::WarmupCosineSchedule). The rate of update s is a
  // function of s alone, so a resumed attempt continues the same schedule.
  LearningRateSchedule schedule = LearningRateSchedule::kConstant;
  int64_t warmup_steps = 0;        // kCosine only. REQUIRES: 0 <= warmup_steps < steps.
  float min_learning_rate = 0.0f;  // kCosine only. REQUIRES: 0 <= min <= learning_rate.
  // The rate of update `step` (zero-based) under this schedule.
  float LearningRateAt(int64_t step) const;
  // The kCosine schedule as nn::WarmupCosineSchedule takes it.
  nn::WarmupCosineOptions CosineOptions() const;
  nn::AdamWOptions adamw;
  // Steps between parameter-hash comparisons. Default: 10. REQUIRES: >= 1.
  int64_t hash_every = 10;
  // Gradient bucket size (fixed for the job). Unit: floats. Default: 1 Mi.
  size_t bucket_floats = size_t{1} << 20;
  collective::AllreduceAlgorithm algorithm = collective::AllreduceAlgorithm::kAuto;
  // Gradient exchange overlapped with the backward pass. The same buckets are reduced
  // in the same way, so parameters have the same bits either way; every rank of a job
  // must use the same setting (the collectives' operation numbers differ). With one
  // rank there is nothing to exchange and the setting does nothing. kAuto overlaps
  // when the transport does not share memory with every peer: between hosts the
  // exchange takes long enough for overlap to shorten steps, while on one host it is a
  // few ms and the extra thread competes with backward for the cores (measurements:
  // docs/benchmarks.md, "overlap"). Default: kAuto.
  ExchangeOverlap overlap = ExchangeOverlap::kAuto;
  // Bound of every collective wait. Unit: ms. Default: 10000.
  int64_t timeout_ms = 10000;
  collective::MembershipOptions membership;
  // Bound on forming a generation. Unit: ms. Default: 20000.
  int64_t form_timeout_ms = 20000;
  // Membership changes after which the attempt gives up. Default: 16.
  int max_reforms = 16;
  // Divergence: when more than this many consecutive steps are skipped for a non-finite
  // gradient, Run fails with OutOfRange naming the steps; so does a run in which no step
  // since step 0 has updated the parameters. Counted within one Run (a resumed attempt
  // starts at 0). 0: the first skipped step fails. REQUIRES: >= 0. Default: 10.
  int64_t max_skipped_steps = 10;
  // Timeline of the steps it wants (step_trace.h): forward, loss sync, backward, the
  // gradient exchange (each bucket with overlap) and the optimiser. Not owned; must
  // outlive Run. Default: none.
  StepTrace* trace = nullptr;
  // Fault injection for tests: NaN into this member's local gradient at steps
  // [inject_nan_step, inject_nan_step + inject_nan_count).
  int64_t inject_nan_step = -1;
  int64_t inject_nan_count = 1;
  int inject_nan_member = -1;

  Status Validate() const;
};

// The loop's own state besides the parameters and the optimiser, as a checkpoint keeps
// it (state(), Resume()).
struct TrainingLoopState {
  int64_t step = 0;           // steps completed; the next one trains on the batch of `step`
  int64_t skipped_steps = 0;  // of those, skipped for a non-finite gradient
  // m_b per branch, and whether it has been set (branch b had targets in some step).
  // Both empty: no EMA yet (every branch starts at its first L_b).
  std::vector<float> ema;
  std::vector<bool> ema_valid;

  // Versioned text form, for nn::TrainingState::data_cursor (floats as C99 hex floats,
  // so that the bits survive):
  //   "wla3.loop/1 step=40 skipped=1 ema=0x1.8p+0,0x1p-3 valid=1,0"
  std::string Encode() const;
  // Errors: InvalidArgument naming what is malformed (another version, a missing or bad
  // field, ema and valid of different lengths).
  static Expected<TrainingLoopState> Decode(const std::string& text);
};

// What a step did, for progress reports and tests.
struct StepReport {
  int64_t step = 0;  // the step just completed (0-based, counting steps before a Resume)
  uint32_t generation = 0;
  int world = 0;
  int rank = 0;
  bool skipped = false;            // non-finite gradient: no update
  float learning_rate = 0;         // of this step's update (TrainingLoopOptions::LearningRateAt)
  // Global L2 norm of the reduced gradient before clipping; NaN on a skipped step.
  double grad_norm = std::numeric_limits<double>::quiet_NaN();
  std::vector<float> branch_loss;  // global L_b (NaN where D_b == 0)
  std::vector<float> ema;          // m_b after the step
  double compute_ms = 0;           // forward + backward + optimizer
  // Gradient allreduce: the time spent exchanging buckets (on the exchange thread, and
  // hidden behind backward as far as it overlapped).
  double comm_ms = 0;
  // The part of the exchange the step waited for after Backward returned: comm_ms
  // without overlap, what backward did not hide with it.
  double comm_wait_ms = 0;
  double wait_ms = 0;       // small allreduce: mostly waiting for the slowest rank
  bool overlapped = false;  // this step's exchange overlapped the backward pass
  uint64_t param_hash = 0;  // set on steps whose hash was compared, else 0
};

struct TrainingResult {
  int64_t steps = 0;  // completed, counting those before a Resume
  int64_t skipped_steps = 0;
  uint32_t generation = 0;
  int world = 0;
  int reforms = 0;
  uint64_t param_hash = 0;
  std::vector<float> ema;
  std::vector<float> branch_loss;  // of the last step
  double samples_per_s = 0;        // global samples per second of this run
  double compute_ms = 0, comm_ms = 0, comm_wait_ms = 0, wait_ms = 0;  // totals
};

class TrainingLoop {
 public:
  // Neither the model nor the transport is owned; both outlive the loop.
  TrainingLoop(DataParallelModel* model, collective::Transport* transport,
               TrainingLoopOptions options);
  ~TrainingLoop();

  // Continues from a checkpoint instead of step 0. Takes the parameters in the model's
  // arena and the state of optimizer() as they are now, so load the checkpoint into
  // both first (nn::LoadCheckpoint with LoadTargets{.optimizer = &optimizer()}); an
  // optimiser left untouched starts with zero moments. Errors: FailedPrecondition (Run
  // was called already), InvalidArgument (step outside [0, options.steps], skipped_steps
  // outside [0, step], ema or ema_valid neither empty nor one per branch).
  Status Resume(const TrainingLoopState& state);

  // The loop's AdamW. From on_step, or after Run, it holds the state after the last
  // completed step (what a checkpoint of that step saves).
  nn::AdamW& optimizer();
  const nn::AdamW& optimizer() const;
  // The state after the last completed step (from on_step: the reported step).
  TrainingLoopState state() const;

  // Trains to options.steps. `cancelled` (may be empty) is asked between steps;
  // `on_step` (may be empty) sees every completed step. Errors: InvalidArgument
  // (branch_weights or branch_normalise not one per branch), FailedPrecondition (fewer
  // than min_world members), Corruption (parameter hashes differ), Cancelled,
  // Timeout/Unavailable after max_reforms membership changes.
  Expected<TrainingResult> Run(const std::function<bool()>& cancelled,
                               const std::function<void(const StepReport&)>& on_step);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace wla3::stages
