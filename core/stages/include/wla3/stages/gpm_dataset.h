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
#include "wla3/jobs/stage_schema.h"
#include "wla3/models/frame_crop.h"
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
  // The part of each head-camera frame that is resized (models/frame_crop.h); the other
  // cameras move with the hands and are read whole. Default: the whole frame.
  models::FrameCrop head_crop;
  // At most this many episodes (sorted by file name); 0: all.
  int max_episodes = 0;
  // An episode is held out when seed % test_seed_mod == test_seed_mod - 1; 0: none.
  int test_seed_mod = 0;
  // Which split to keep: false the training episodes, true the held-out ones.
  bool held_out = false;
  // Only episodes of these tasks ("eraser", ...); empty: all.
  std::vector<std::string> tasks;
  // Skip episodes whose recording did not reach its goal: a policy imitating a failed
  // demonstration learns the failure. The policy stages set it; LAC-WM, which learns how
  // scenes evolve, keeps every episode. A partial recording (a demonstration's first
  // steps, stopped by request) is kept: its steps are the demonstrator's.
  bool successful_only = false;
};

// Reads every *.h5 of the folders `episodes_dirs` (in file-name order within each, the
// folders in turn) and, when `annotations_dir` is not empty, its
// <stem>.wlam annotation (an episode without one keeps no latents: its latent branch
// and SLA target are masked out). Errors: NotFound (no episodes), the readers' errors
// with the file named, InvalidArgument (an unknown embodiment, an annotation whose
// transitions do not match the episode).
Expected<std::vector<gpm::PolicyEpisode>> LoadPolicyEpisodes(
    const std::vector<std::string>& episodes_dirs, const std::string& annotations_dir,
    const PolicyDataOptions& options);
inline Expected<std::vector<gpm::PolicyEpisode>> LoadPolicyEpisodes(
    const std::string& episodes_dir, const std::string& annotations_dir,
    const PolicyDataOptions& options) {
  return LoadPolicyEpisodes(std::vector<std::string>{episodes_dir}, annotations_dir, options);
}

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

// How the GPM trainer spreads a batch over embodiment families (the stage option
// family_weights). Empty: every recorded step of every episode is equally likely, so a
// family's share of a batch is its share of the frames. Otherwise family f (indexed as
// gpm::EmbodimentIndex: 0 g1, 1 human, 2 umi) fills a share weight[f] / sum of the
// weights of the families that have episodes, and within a family every step is equally
// likely. Lets gpm_post visit the frames of the robot it serves as often as it needs,
// whatever the other families' episode lengths.
struct FamilyWeights {
  std::vector<double> weight;  // empty, or one per embodiment family, each >= 0
  bool empty() const { return weight.empty(); }
};
// "g1=3,human=1,umi=1" (families not named get 0; "" gives the empty weights). Errors:
// InvalidArgument naming the entry (unknown family, a weight that is not a finite
// number >= 0, a family named twice, every weight 0).
Expected<FamilyWeights> ParseFamilyWeights(const std::string& text);

// How the GPM trainer draws and perturbs its samples (stage options family_weights,
// augment_shift, augment_colour, augment_brightness). The defaults draw every recorded step equally
// and leave frames as recorded.
struct GpmSampling {
  FamilyWeights family_weights;
  // The share of each batch drawn from expert takeovers (episodes with takeover_step >
  // 0, DAgger data), the rest from the other episodes by family_weights; every step
  // within either part equally likely. Lets the demonstrations keep their share however
  // many takeovers are aggregated. < 0: no split (takeovers are episodes like any
  // other). REQUIRES: < 0 or within [0, 1]. Default: -1
  double takeover_share = -1;
  // Each camera frame of a training sample moves by a whole number of pixels in
  // [-shift_px, shift_px] along each axis (edge pixels repeat), drawn per sample and
  // camera: the policy must read where things are relative to each other, not from one
  // fixed pixel. REQUIRES: 0 <= shift_px < image_size / 2.
  int shift_px = 0;
  // Each training sample's frames (all its cameras alike, as one light would) are
  // scaled per colour channel by a gain in [1 - c, 1 + c] and offset by a brightness in
  // [-c / 2, c / 2], then clipped to [0, 1]. REQUIRES: 0 <= colour_jitter <= 1.
  float colour_jitter = 0.0f;
  // Each training sample's frames (all cameras alike) are scaled by one gain in
  // [1 - b, 1 + b] for every channel, then clipped to [0, 1]: the light's intensity
  // changes and hues do not, which colour_jitter's per-channel gains would change.
  // Applied after colour_jitter. REQUIRES: 0 <= brightness_jitter <= 1.
  float brightness_jitter = 0.0f;
  Status Validate(int64_t image_size) const;
};

// The sampling options of gpm_mid and gpm_post (family_weights, takeover_share,
// augment_shift, augment_colour), checked against the episodes they will draw from and the model's
// frame size. Errors: InvalidArgument / FailedPrecondition with `stage` in front.
Expected<GpmSampling> ReadGpmSampling(const jobs::StageOptions& options,
                                      const std::vector<gpm::PolicyEpisode>& episodes,
                                      int64_t image_size, const std::string& stage);

// Applies GpmSampling's shift, colour and brightness jitter to sample i of `batch` (frames
// of `size` x `size`), every draw from `seed`. Identity when all three are 0.
void AugmentGpmSample(const GpmSampling& sampling, uint64_t seed, int64_t size,
                      gpm::GpmBatch* batch, int64_t i);

// GPM: branches kBranchLatent, kBranchRobot, kBranchSemantic (gpm.h). Every sample's
// masks come from gpm::FillGpmSample (the data mixture lives there).
class GpmTrainModel final : public DataParallelModel {
 public:
  // `arena` holds the model (built by the caller, who may load weights into it before
  // training); both it and `episodes` outlive this object. REQUIRES: with non-empty
  // family weights, some family with a positive weight has episodes
  // (CheckFamilyWeights); sampling.Validate(image size).ok().
  GpmTrainModel(const std::vector<gpm::PolicyEpisode>* episodes, const gpm::GpmModel* model,
                nn::ParameterArena* arena, uint64_t seed, int64_t global_batch,
                GpmSampling sampling = {});
  // FailedPrecondition when non-empty `weights` give every family with episodes weight 0.
  static Status CheckFamilyWeights(const std::vector<gpm::PolicyEpisode>& episodes,
                                   const FamilyWeights& weights);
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
  // With family weights: the candidates of each family and the cumulative share of each
  // (with a takeover share, of the episodes that are not takeovers).
  std::array<std::vector<std::pair<int, int>>, gpm::kNumEmbodiments> family_index_;
  // With a takeover share: the takeovers' candidates, and the other episodes' when there
  // are no family weights.
  std::vector<std::pair<int, int>> takeover_index_, demo_index_;
  std::array<double, gpm::kNumEmbodiments> family_cumulative_{};
  bool by_family_ = false;
  GpmSampling sampling_;
  std::unique_ptr<tensor::Tape> tape_;
  std::array<tensor::Tensor, gpm::kNumBranches> numerators_;
};

}  // namespace wla3::stages
