// Data and data-parallel models of the LAC-WM and GPM stages (docs/gpm.md): recorded
// episodes (docs/data-format.md) with their WLAM annotations (annotate_stage.h) as
// models::gpm::PolicyEpisode, and DataParallelModel adapters for the training loop.
//
// Sampling follows DESIGN.md §5: sample k of the batch of step s is candidate
// HashCounter(seed, s * B + k) % candidates, and every draw of that sample (tau, noise,
// condition modes) is seeded by SampleSeed(seed, s, k), so W ranks on B / W samples
// compute what one rank computes on B.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/models/gpm/data.h"
#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/tokenizer.h"
#include "wla3/models/lacwm/lacwm.h"
#include "wla3/nn/parameter_arena.h"
#include "wla3/stages/training_loop.h"
#include "wla3/tensor/tensor.h"

namespace wla3::stages {

namespace gpm = models::gpm;
namespace lacwm = models::lacwm;

struct PolicyDataOptions {
  // Frames are resized to image_size x image_size. Default: 32.
  int image_size = 32;
  // At most this many episodes (sorted by file name); 0: all.
  int max_episodes = 0;
  // An episode is held out when seed % test_seed_mod == test_seed_mod - 1; 0: none.
  int test_seed_mod = 0;
  // Which split to keep: false the training episodes, true the held-out ones.
  bool held_out = false;
  // Only episodes of these tasks ("eraser", ...); empty: all.
  std::vector<std::string> tasks;
};

// Reads every *.h5 of `episodes_dir` and, when `annotations_dir` is not empty, its
// <stem>.wlam annotation (an episode without one keeps no latents: its latent branch
// and SLA target are masked out). Errors: NotFound (no episodes), the readers' errors
// with the file named, InvalidArgument (an unknown embodiment, an annotation whose
// transitions do not match the episode).
Expected<std::vector<gpm::PolicyEpisode>> LoadPolicyEpisodes(const std::string& episodes_dir,
                                                             const std::string& annotations_dir,
                                                             const PolicyDataOptions& options);

// Every instruction of `episodes`.
std::vector<std::string> Instructions(const std::vector<gpm::PolicyEpisode>& episodes);

// LAC-WM: branches 0 velocity (count n H_v P F), 1 temporal difference; the loop runs
// with normalise = false and branch weights {1, lambda_temporal} so the loss is the
// paper's objective.
class LacwmTrainModel final : public DataParallelModel {
 public:
  // `episodes` must outlive the model; only those with latents and more than H_v steps
  // give candidates.
  LacwmTrainModel(const std::vector<gpm::PolicyEpisode>* episodes,
                  const lacwm::LacwmOptions& options, uint64_t seed, int64_t global_batch);
  nn::ParameterArena& arena() override { return arena_; }
  int num_branches() const override { return 2; }
  void Forward(int64_t step, int64_t begin, int64_t end, float* counts, float* numerators) override;
  void Backward(const float* weights) override;
  lacwm::LacwmModel& model() { return model_; }
  int64_t num_candidates() const { return static_cast<int64_t>(index_.size()); }

 private:
  const std::vector<gpm::PolicyEpisode>* episodes_;
  lacwm::LacwmOptions options_;
  gpm::Tokenizer tokenizer_;
  uint64_t seed_;
  int64_t global_batch_;
  nn::ParameterArena arena_;
  lacwm::LacwmModel model_;
  std::vector<std::pair<int, int>> index_;
  std::unique_ptr<tensor::Tape> tape_;
  std::array<tensor::Tensor, 2> numerators_;
};

// Future-feature error of a LAC-WM on `episodes` (every `stride`-th valid t): features
// sampled by `flow_steps` Euler steps from noise seeded per sample, compared with
// E_vis of the true future frames (mean squared error per element), in four modes.
struct LacwmEvaluation {
  int64_t samples = 0;
  double mse_latent_and_language = 0, mse_latent = 0, mse_language = 0, mse_observation = 0;
  double mse_zero = 0;  // predicting y = 0 (the scale of the target)
};
LacwmEvaluation EvaluateLacwm(const lacwm::LacwmModel& model,
                              const std::vector<gpm::PolicyEpisode>& episodes, int stride,
                              int flow_steps, uint64_t seed);

// GPM: branches kBranchLatent, kBranchRobot, kBranchSemantic (gpm.h). Every sample's
// masks come from gpm::FillGpmSample (the data mixture lives there).
class GpmTrainModel final : public DataParallelModel {
 public:
  // `arena` holds the model (built by the caller, who may load weights into it before
  // training); both it and `episodes` outlive this object.
  GpmTrainModel(const std::vector<gpm::PolicyEpisode>* episodes, const gpm::GpmModel* model,
                nn::ParameterArena* arena, uint64_t seed, int64_t global_batch);
  nn::ParameterArena& arena() override { return *arena_; }
  int num_branches() const override { return gpm::kNumBranches; }
  void Forward(int64_t step, int64_t begin, int64_t end, float* counts, float* numerators) override;
  void Backward(const float* weights) override;
  int64_t num_candidates() const { return static_cast<int64_t>(index_.size()); }
  // The (episode, t) of global sample k at `step`.
  std::pair<int, int> Candidate(int64_t step, int64_t k) const;

 private:
  const std::vector<gpm::PolicyEpisode>* episodes_;
  const gpm::GpmModel* model_;
  nn::ParameterArena* arena_;
  gpm::Tokenizer tokenizer_;
  uint64_t seed_;
  int64_t global_batch_;
  std::vector<std::pair<int, int>> index_;
  std::unique_ptr<tensor::Tape> tape_;
  std::array<tensor::Tensor, gpm::kNumBranches> numerators_;
};

// Open-loop robot-action error on held-out demos: for every `stride`-th step of every
// episode with robot actions, one chunk by `flow_steps` Euler steps (noise seeded by
// (seed, sample)); squared error on the valid, existing coordinates in the policy's
// standardised units, averaged per coordinate. The mean-action baseline predicts the
// training mean (0 in these units).
struct OpenLoopEvaluation {
  int64_t chunks = 0;
  double coordinates = 0;
  double mse = 0;
  double mse_mean_action = 0;
  double mse_first_step = 0;  // the first action of each chunk only
  double mse_first_step_mean_action = 0;
};
OpenLoopEvaluation EvaluateOpenLoop(const gpm::GpmModel& model,
                                    const std::vector<gpm::PolicyEpisode>& episodes, int stride,
                                    int flow_steps, uint64_t seed);

}  // namespace wla3::stages
