// LAC-WM: the Latent Action-Conditioned World Model (paper §3.2 "Dynamics" and
// Appendix B "LAC-WM Flow Matching"; DESIGN.md §6).
//
//   LacwmOptions o = LacwmOptions::Preset("tiny").value();
//   o.vocabulary = tokenizer.Serialize();
//   nn::ParameterArena arena(seed);
//   LacwmModel wm(arena, o);
//   LacwmBatch b(o, n);                       // frames, words, latents, conditions, tau, noise
//   LacwmOutput out = wm.Forward(b);          // v_hat and v* [n, H_v * P, F]
//   LacwmLossSums l = LacwmLosses(out, o);    // velocity and temporal-difference sums
//   Tensor h_wm = wm.FirstFrameFeatures(frames, words);   // H^wm [n, P, dim]
//
// Visual encoder E_vis. No pretrained network can be fetched here, so f_t is a fixed
// random projection of the primary (head) camera's patches: f_t[p] = W (x_p - 0.5),
// x_p the 3 x patch x patch pixels of patch p in [0, 1], W [F, 3 p p] drawn once from
// N(0, 1 / (3 p p)) (parameter "lacwm.evis.proj", frozen from construction, so the
// optimiser never changes it and it travels with every checkpoint). Why this one:
// (1) it is frozen by construction and needs no training data, so LAC-WM's target space
// cannot collapse (a jointly trained encoder could map every frame to a constant and
// make the flow loss zero); (2) random projections approximately preserve distances
// between patches (Johnson-Lindenstrauss), so moving objects and arms change f; (3) it
// does not depend on the WLAM checkpoint, whose image tokenizer is trained for
// transitions rather than for single frames and would change whenever WLAM is retrained.
// Features are per patch: f_t is [P, F] with P = (image_size / patch)^2.
//
// u_psi is a transformer over one token sequence per sample
//   [ frame f_t (P) | words (max_words) | latent chunk Z_t (H_v) | noised future x_tau (H_v P) ]
// with learned position embeddings per group, the flow time tau added (sinusoidal
// embedding -> MLP) to the future tokens only, and a block-causal keep mask:
//   frame and word tokens attend to frame and (kept, non-pad) word tokens;
//   latent tokens additionally to (kept) latent tokens;
//   future tokens to everything kept.
// So the outputs at the frame positions depend only on the observation and the
// instruction: they are the causal first-frame features H^wm that the policy reads
// (computed without latents, noise or tau). Dropping a condition blocks its tokens as
// keys for every query (the paper's four modes: observation-only, language,
// latent-action, both).
//
// Thread-safety: Forward may run concurrently on distinct threads only under
// NoGradGuard; the arena is read-only for it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/models/frame_crop.h"
#include "wla3/nn/attention.h"
#include "wla3/nn/layers.h"
#include "wla3/nn/parameter_arena.h"
#include "wla3/tensor/ops.h"

namespace wla3::models::lacwm {

using tensor::Tensor;

inline constexpr int kLatentDim = 32;

struct LacwmOptions {
  // Frames are image_size x image_size RGB. REQUIRES: divisible by patch.
  int64_t image_size = 32;
  int64_t patch = 8;
  // The part of the head camera's frame that is resized to image_size (frame_crop.h);
  // the policy built on this world model reads the same. Default: the whole frame.
  FrameCrop head_crop;
  // F: width of the frozen visual feature per patch. REQUIRES: >= 1.
  int64_t feature_dim = 32;
  // H_v: future frames predicted (and latent actions conditioned on). REQUIRES: >= 2
  // (the temporal-difference term needs two positions).
  int horizon = 4;
  int64_t dim = 64;  // REQUIRES: divisible by num_heads
  int num_heads = 4;
  int layers = 2;
  int max_words = 16;
  // Tokenizer::Serialize() of the instruction vocabulary.
  std::string vocabulary;
  // Independent drop rates of the language and latent conditions (training only).
  // REQUIRES: in [0, 1]. Default: 0.3 each.
  float p_drop_language = 0.3f;
  float p_drop_latent = 0.3f;
  // lambda_temporal of the temporal-difference regulariser. REQUIRES: >= 0.
  float lambda_temporal = 0.5f;

  // tiny (dim 64, 2 layers, H_v 4), small (dim 128, 4 layers, H_v 6), paper-like widths
  // are out of reach on CPUs and not offered.
  static Expected<LacwmOptions> Preset(const std::string& name);
  Status Validate() const;
  int64_t patches() const { return (image_size / patch) * (image_size / patch); }
  int64_t vocabulary_size() const;
  // Identifies the architecture (checkpoint model_config); drop rates and lambda are
  // training settings and not part of it.
  std::string ConfigString() const;
  static Expected<LacwmOptions> FromConfigString(const std::string& config);
};

// Which conditions one training sample keeps (the four modes).
struct ConditionMode {
  bool language = true;
  bool latent = true;
};
// Draws the mode of one sample from its seed: language and latent are dropped
// independently with the configured rates. Pure function of (seed, options).
ConditionMode SampleConditionMode(uint64_t seed, const LacwmOptions& options);

// A batch in host memory.
struct LacwmBatch {
  LacwmBatch(const LacwmOptions& options, int64_t n);
  int64_t n = 0;
  std::vector<float> frame;          // [n, 3, S, S] the current head frame I_t, in [0, 1]
  std::vector<float> future;         // [n, H_v, 3, S, S] frames t+1 .. t+H_v
  std::vector<int64_t> words;        // [n, max_words] token ids
  std::vector<float> latents;        // [n, H_v, 32] Z_t (standardised by the caller)
  std::vector<float> keep_language;  // [n] 1 keeps the instruction
  std::vector<float> keep_latent;    // [n] 1 keeps Z_t
  std::vector<float> tau;            // [n] flow time in [0, 1]
  std::vector<float> noise;          // [n, H_v * P, F] epsilon
};

struct LacwmOutput {
  Tensor v_hat;   // [n, H_v * P, F] predicted velocity, time-major (position i = i / P)
  Tensor v_star;  // [n, H_v * P, F] target y - epsilon (no gradient)
};

// Sums of the two terms of the objective over the batch, with their element counts,
// so that data-parallel training divides by global counts:
//   velocity = sum ||v_hat - v*||^2              count_velocity = n H_v P F
//   temporal = sum ||D v_hat - D v*||^2           count_temporal = n (H_v - 1) P F
// where (D v)_i = v_{i+1} - v_i along the H_v future positions (per patch). The loss is
// velocity / count_velocity + lambda_temporal temporal / count_temporal (the paper's
// expectation of both squared norms, per element).
struct LacwmLossSums {
  Tensor velocity, temporal;  // rank-0
  double count_velocity = 0, count_temporal = 0;
};
LacwmLossSums LacwmLosses(const LacwmOutput& out, const LacwmOptions& options);

class LacwmModel {
 public:
  // Registers every parameter under "lacwm." in `arena` (which must outlive the
  // model) and freezes "lacwm.evis." and "lacwm.norm.". REQUIRES: options.Validate().ok().
  LacwmModel(nn::ParameterArena& arena, const LacwmOptions& options);
  const LacwmOptions& options() const { return options_; }

  // E_vis: frames [m, 3, S, S] -> [m, P, F] (never differentiated).
  Tensor VisualFeatures(const Tensor& frames) const;
  // Training forward: x_tau = (1 - tau) eps + tau y with y = E_vis(future), v* = y - eps.
  LacwmOutput Forward(const LacwmBatch& batch) const;
  // The velocity field for given noised futures x [n, H_v P, F] (sampling, tests).
  Tensor Velocity(const LacwmBatch& batch, const Tensor& x) const;
  // H^wm: the final-norm outputs at the frame positions given frame [n, 3, S, S] and
  // words [n, max_words] (language kept, no latents): [n, P, dim].
  Tensor FirstFrameFeatures(const Tensor& frame, const std::vector<int64_t>& words) const;

  // The standardisation (z - mean) / std the data code applies to latent actions, kept
  // as frozen parameters "lacwm.norm.latent_mean" / ".latent_std" [32] so that it
  // travels with the checkpoint. REQUIRES (setter): 32 floats each, std > 0.
  const float* latent_mean() const;
  const float* latent_std() const;
  void SetLatentStatistics(const float* mean, const float* std);

 private:
  // Runs the blocks; returns final-norm outputs for the whole sequence.
  Tensor Run(const Tensor& frame, const std::vector<int64_t>& words, const Tensor* latents,
             const Tensor* x, const std::vector<float>* tau,
             const std::vector<float>& keep_language, const std::vector<float>& keep_latent) const;

  LacwmOptions options_;
  nn::ParameterArena* arena_;
  nn::ParamId evis_ = -1, latent_mean_ = -1, latent_std_ = -1, frame_pos_ = -1, words_ = -1,
              word_pos_ = -1, latent_pos_ = -1, future_pos_ = -1;
  nn::Linear frame_in_, latent_in_, future_in_, time_fc1_, time_fc2_, head_;
  std::vector<nn::TransformerBlock> blocks_;
  nn::LayerNorm norm_;
};

}  // namespace wla3::models::lacwm
