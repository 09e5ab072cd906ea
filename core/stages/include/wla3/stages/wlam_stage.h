// The `wlam` stage: WLAM pre-training (paper §3.1, Appendix A; docs/wlam.md) on recorded
// episodes, data-parallel through the shared TrainingLoop (training_loop.h).
//
// Sampling (DESIGN.md §5): the transitions of the dataset are every (episode, t) with
// t + h_max + (h_max - 1 if overlap) < steps, over the episodes that have at least one
// stream the input variant uses. Global sample k of step s is transition
// HashCounter(seed, s * B + k) mod N; its random draws (cross-modal dropout mask, the
// endpoint offset h uniform in [h_min, h_max], the overlap shift delta uniform in
// [1, h-1], reparameterisation noise) come from Rng(SampleSeed(seed, s, k)), so they do
// not depend on which rank computes them. The paper's objective is an expectation over
// offsets, and annotation runs at h = 1, so the default range includes 1. With
// h_min == h_max no offset is drawn, and the stream of draws is that of a fixed h. The
// state change of an h-step transition is in units of the h-step spread
// (WlamModel::state_change_std(h)); the DIS flow targets are cached at h_max only, so a
// sample of a shorter offset has no flow or patch-flow target.
//
// Branches (the loop's masked-loss ratios of global sums): pixel, flow, depth, state,
// flow_patch, kl, overlap, weighted by lambda_pixel, lambda_flow, lambda_depth,
// lambda_state, lambda_flow_patch, beta, lambda_overlap. Unless `normalise` is set, the loop runs
// without EMA normalisation, so the update follows L_WLAM = L_rec + lambda_overlap L_overlap + beta
// KL exactly. overlap_exchange (auto | on | off) is the loop's TrainingLoopOptions::overlap.
//
// Checkpoints (rank 0, RunStageTraining in stage_training.h): <artifact_dir>/checkpoints/
// step-<s>/wlam.ckpt every checkpoint_interval steps (nn::SaveCheckpoint, model config =
// WlamOptions; with the AdamW moments and the loop state: step, EMA), announced with
// Reporter::Checkpoint; the final parameters go to <artifact_dir>/wlam.ckpt. A resumed
// attempt loads all of ctx.attempt.resume_path and continues as the uninterrupted run
// would (same samples, moments and bias-correction step); a checkpoint without moments
// (written before they were saved) resumes from its parameters with fresh moments, and
// the log says so.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wla3/jobs/stage_schema.h"
#include "wla3/models/wlam/losses.h"
#include "wla3/stages/stage.h"
#include "wla3/stages/training_loop.h"
#include "wla3/stages/wlam_dataset.h"

namespace wla3::stages {

struct WlamTrainOptions {
  wlam::WlamOptions model;
  uint64_t seed = 1;
  // Endpoint offsets drawn per sample. REQUIRES: 1 <= h_min <= h_max, and
  // h_max < the shortest episode.
  int h_min = 1, h_max = 2;
  bool overlap = true;  // overlap consistency (for samples with h > 1)
  bool dropout = true;  // cross-modal transition dropout
  // Divide each reconstruction branch by the EMA of its global value (the paper's
  // per-branch normaliser, as in GPM); KL and overlap keep their raw weights.
  bool normalise_reconstruction = false;
  // Which branches the training loop normalises (normalise_reconstruction).
  std::vector<bool> BranchNormalise() const;
  float dropout_p = 0.5f;  // per-stream drop probability
  float lambda_pixel = 1.0f, lambda_flow = 0.1f, lambda_depth = 1.0f, lambda_state = 1.0f;
  float lambda_flow_patch = 1.0f;
  float lambda_overlap = 0.1f, beta = 1e-4f;
  int64_t global_batch = 16;
  // Added to the loop's step to index the sample stream (a resumed attempt).
  int64_t step_offset = 0;
  Status Validate() const;
  std::vector<float> BranchWeights() const;  // in wlam::Branch order
};

// Reads the `wlam` stage's options (schema in core/jobs) into WlamTrainOptions.
Expected<WlamTrainOptions> WlamTrainOptionsFrom(const jobs::StageOptions& options, uint64_t seed);

class WlamTrainModel final : public DataParallelModel {
 public:
  // `data` must outlive the model. Sets the model's state and patch-flow statistics
  // from `data`.
  WlamTrainModel(const WlamDataset* data, const WlamTrainOptions& options);
  ~WlamTrainModel() override;
  nn::ParameterArena& arena() override { return arena_; }
  int num_branches() const override { return wlam::kNumBranches; }
  void Forward(int64_t step, int64_t begin, int64_t end, float* counts, float* numerators) override;
  void Backward(const float* weights) override;

  const wlam::WlamModel& model() const { return model_; }
  int64_t num_transitions() const { return static_cast<int64_t>(index_.size()); }

  // What global sample k of `step` is.
  struct Draw {
    int episode = 0;
    int t = 0;
    int h = 1;      // endpoint offset
    int delta = 0;  // 0: no overlap pair
    wlam::StreamMask mask;
  };
  Draw DrawSample(int64_t step, int64_t k) const;

 private:
  const WlamDataset* data_;
  WlamTrainOptions options_;
  nn::ParameterArena arena_;
  wlam::WlamModel model_;
  std::vector<std::pair<int, int>> index_;  // (episode, t)
  std::unique_ptr<tensor::Tape> tape_;
  std::array<tensor::Tensor, wlam::kNumBranches> numerators_;
};

std::unique_ptr<Stage> MakeWlamStage();

}  // namespace wla3::stages
