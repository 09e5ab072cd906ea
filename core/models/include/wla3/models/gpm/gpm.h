// The generalist policy model (paper §3.2 and Appendix B; DESIGN.md §6): the VLM V_xi
// with the semantic query and SLA head, and the LARA expert F_eta, a time-conditioned
// Perceiver flow-matching expert over joint chunks X = [z_bar ; a_rob].
//
//   GpmOptions o = GpmOptions::Preset("tiny").value();
//   o.vocabulary = tokenizer.Serialize();  o.sla_dim = 64;   // WLAM feature width
//   nn::ParameterArena arena(seed);
//   GpmModel model(arena, o);              // registers "gpm.*" (+ frozen "lacwm.*")
//   GpmBatch b(o, n);                      // data.h fills it from episodes
//   GpmForward f = model.Forward(b);
//   GpmLossSums l = GpmLosses(o, b, f);    // per-branch masked sums and counts
//
// VLM tokens, one sequence per sample (bidirectional; absent cameras and pad words are
// blocked as keys): [ camera slot 0 patches | slot 1 | slot 2 | keypoint tokens | words |
// q_sem ]; each camera slot has its own patch embedding; q_sem (mid-training of the
// full variant only) is a learned token whose output feeds the SLA head P_sem -> c_hat_seg.
// With keypoints K > 0, each camera slot also has a convolutional stem with spatial
// softmax (nn::KeypointEncoder) whose K image coordinates, flattened, are projected to
// one token per slot: the visual tokenizer is ours to choose (the paper's VLM is
// pretrained), and continuous keypoints locate a small object that the 8 px patches of
// a 32 px frame blur. H^vlm is every VLM output token.
//
// Policy context H_pol = [ H^vlm ; LN(P_wm(H^wm)) ; P_state(r_pol) ] where H^wm is the
// frozen LAC-WM's causal first-frame features of the primary camera and instruction
// (variants with LAC-WM), and the last token carries the 32-D state condition r_pol.
// The expert embeds the noised chunk X_tau [n, 30, W] (W = 64 with the latent branch,
// 32 without) into 30 query tokens, adds a learned step embedding and the flow time
// (sinusoidal -> MLP), runs expert_layers Perceiver blocks (cross-attention to H_pol,
// then self-attention over the 30 tokens) and maps back to a velocity [n, 30, W].
//
// Variants (the paper's cumulative ablation):
//   baseline  VLM + Perceiver flow-matching expert, robot actions only (W = 32)
//   lacwm     + LAC-WM context
//   lara      + the latent branch (W = 64)
//   full      + SLA (q_sem, P_sem, L_sem) in mid-training
// Post-training (phase kPost) never has q_sem, the SLA head or L_sem.
//
// Parameters: "gpm.vlm.*" (the stems "gpm.vlm.keypoints.<slot>.*"), "gpm.sem.*" (q_sem and P_sem),
// "gpm.wm.*" (P_wm and its LN), "gpm.expert.*", frozen "gpm.norm.*" (standardisation, travels with
// checkpoints) and, with LAC-WM, the frozen "lacwm.*" (copied from the lacwm checkpoint).
//
// Thread-safety: Forward may run concurrently on distinct threads only under
// NoGradGuard. Sample and SampleReference may run concurrently on distinct threads:
// they record nothing, or (guided Sample) only on a tape private to the calling thread.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "wla3/catalogue/embodiment.h"
#include "wla3/common/status.h"
#include "wla3/models/frame_crop.h"
#include "wla3/models/gpm/interface.h"
#include "wla3/models/lacwm/lacwm.h"
#include "wla3/nn/attention.h"
#include "wla3/nn/conv.h"
#include "wla3/nn/embedding.h"
#include "wla3/nn/layers.h"
#include "wla3/nn/parameter_arena.h"
#include "wla3/tensor/ops.h"

namespace wla3::models::gpm {

using tensor::Tensor;

// Camera slots (0 head, the primary view; 1 hand_left; 2 hand_right) and embodiment
// profiles (0 agibot_g1, 1 human_hand, 2 umi_gripper): catalogue/embodiment.h.
using catalogue::CameraSlot;
using catalogue::EmbodimentIndex;
using catalogue::kCameraSlotNames;
using catalogue::kNumCameraSlots;
using catalogue::kNumEmbodiments;
// Native action coordinates that GpmOptions::relative_actions predicts as a change from
// the state's coordinate of the same index: g1's 14 arm joints and UMI's tool position
// (state and action share one layout, data.h). Gripper widths and orientations stay
// absolute: a gripper is open or closed wherever it starts.
bool IsRelativeActionCoordinate(int embodiment, int j);

// Loss branches as the training loop sees them.
inline constexpr int kBranchLatent = 0;
inline constexpr int kBranchRobot = 1;
inline constexpr int kBranchSemantic = 2;
inline constexpr int kBranchObject = 3;               // locate_object's auxiliary regression
inline constexpr float kObjectRestTolerance = 0.01f;  // m; GpmOptions::locate_at_rest
inline constexpr int kNumBranches = 4;

enum class Variant { kBaseline, kLacwm, kLara, kFull };
std::string VariantName(Variant v);
Expected<Variant> ParseVariant(const std::string& name);

enum class Phase { kMid, kPost };
std::string PhaseName(Phase p);  // "gpm_mid", "gpm_post"

struct GpmOptions {
  Variant variant = Variant::kFull;
  Phase phase = Phase::kMid;
  // Camera frames are image_size x image_size. REQUIRES: divisible by patch.
  int64_t image_size = 32;
  int64_t patch = 8;
  // The part of the head camera's frame that is resized to image_size (frame_crop.h), in
  // training and at inference alike. REQUIRES: equal to world_model.head_crop when the
  // variant has a world model. Default: the whole frame.
  FrameCrop head_crop;
  // Keypoints per camera of the convolutional stem; 0: patch tokens only.
  // REQUIRES: 0 <= keypoints <= 64, and image_size >= 4 when keypoints > 0.
  int64_t keypoints = 0;
  // Stride of the stem's first convolution (nn::KeypointEncoderOptions::first_stride):
  // 2 lets a 64 px frame feed the stem at the cost of a 32 px one.
  // REQUIRES: 1 or 2; image_size >= 4 * stem_stride when keypoints > 0.
  int64_t stem_stride = 1;
  // Robot actions relative to the state the chunk is requested at: the standardised
  // target of coordinate j at chunk step k is (a_{t+k,j} - s_{t,j} - mean_j) / std_j for
  // the coordinates IsRelativeActionCoordinate names, with mean and std of those
  // differences; the others stay absolute. false: every coordinate absolute.
  bool relative_actions = false;
  // An auxiliary head that regresses the manipulated object's world position (3-D,
  // standardised by frozen "gpm.norm.object_*" statistics) from the VLM's output at
  // the head camera's keypoint token, trained as branch kBranchObject on recordings
  // that carry data::kObjectPosition. It supervises the visual path with where the
  // object is, which the action loss teaches only weakly from a few scenes; the policy
  // never reads the head, so inference is unchanged. REQUIRES: keypoints > 0.
  bool locate_object = false;
  // locate_object trains only on the steps where the object still rests where the
  // episode found it (within kObjectRestTolerance of its first position): the steps the
  // reach depends on, and the only ones where vision alone can answer (once the object
  // is carried, the arm's state tells where it is). REQUIRES: locate_object.
  bool locate_at_rest = false;
  int64_t dim = 64;  // VLM width. REQUIRES: divisible by num_heads.
  int num_heads = 4;
  int vlm_layers = 2;
  int max_words = 16;
  std::string vocabulary;  // Tokenizer::Serialize()
  // Width of the SLA target c_seg (the WLAM transition-feature width). REQUIRES: >= 1.
  int64_t sla_dim = 64;
  int64_t expert_dim = 64;  // REQUIRES: divisible by num_heads.
  int expert_layers = 2;
  // The frozen world model (variants with LAC-WM); its vocabulary must equal ours.
  lacwm::LacwmOptions world_model;

  bool HasWorldModel() const { return variant != Variant::kBaseline; }
  bool HasLatentBranch() const { return variant == Variant::kLara || variant == Variant::kFull; }
  bool HasSemantic() const { return variant == Variant::kFull && phase == Phase::kMid; }
  int64_t chunk_width() const { return HasLatentBranch() ? kLatentDim + kActionDim : kActionDim; }
  int64_t patches() const { return (image_size / patch) * (image_size / patch); }
  // VLM tokens per sample before the words: every slot's patches and keypoint token.
  int64_t camera_tokens() const { return kNumCameraSlots * (patches() + (keypoints > 0 ? 1 : 0)); }
  int64_t vocabulary_size() const;

  // tiny (dims 64, 2 + 2 layers) and small (dims 128, 4 + 3 layers).
  static Expected<GpmOptions> Preset(const std::string& name);
  Status Validate() const;
  // "<phase> variant=... key=value ... || <lacwm config>"; the phase name leads so that
  // a checkpoint's kind can be read from its model_config.
  std::string ConfigString() const;
  static Expected<GpmOptions> FromConfigString(const std::string& config);
};

// A batch in host memory (filled by data.h or by inference).
struct GpmBatch {
  GpmBatch(const GpmOptions& options, int64_t n);
  int64_t n = 0;
  std::array<std::vector<float>, kNumCameraSlots> images;  // [n, 3, S, S] in [0, 1]
  std::vector<float> camera_present;                       // [n, 3]
  std::vector<int64_t> words;                              // [n, max_words]
  std::vector<float> state;            // [n, 32] r_pol, standardised; zeros for human
  std::vector<float> latents;          // [n, 30, 32] standardised z_bar targets
  std::vector<float> latent_mask;      // [n, 30] 1 where z_bar_{t+k} exists
  std::vector<float> actions;          // [n, 30, 32] standardised robot-action interface
  std::vector<float> action_mask;      // [n, 30, 32] m_rob (valid coordinates and steps)
  std::vector<float> c_seg;            // [n, sla_dim] SLA target
  std::vector<float> sla_mask;         // [n] 1 where c_seg exists
  std::vector<float> object_position;  // [n, 3] standardised; locate_object only
  std::vector<float> object_mask;      // [n] 1 where the sample has it
  std::vector<float> tau;              // [n]
  std::vector<float> noise;            // [n, 30, W] epsilon
  int primary_slot(int64_t i) const;   // head when present, else the first present slot
};

// Guidance of Sample toward a partly known chunk: real-time chunking as inpainting
// (Black et al. 2025, "Real-Time Execution of Action Chunking Flow Policies"; the
// inference-side contract is RtcGuidance in inference.h). At every Euler step the
// velocity is corrected by the pseudo-inverse guidance of that paper,
//   v <- v + min(beta, (1 - tau) / (tau r^2)) (Y - X1_hat)^T diag(M) dX1_hat/dX,
//   X1_hat = X + (1 - tau) v,  r^2 = (1 - tau)^2 / (tau^2 + (1 - tau)^2),
// where the vector-Jacobian product runs back through the expert (one recorded forward
// and one backward per step, gradients with respect to X only; no parameter gradient is
// computed or written). The gain at tau = 0 is beta.
struct SampleGuide {
  std::vector<float> target;  // [n, 30, W] Y in standardised units
  // [n, 30, W] M: the weight of each element in [0, 1]; 0 leaves the element free.
  std::vector<float> weight;
  float max_guidance = 5.0f;  // beta. REQUIRES: > 0
};

struct GpmForward {
  Tensor v_hat;       // [n, 30, W]
  Tensor v_star;      // [n, 30, W], no gradient
  Tensor c_hat;       // [n, sla_dim]; undefined without the semantic head
  Tensor object_hat;  // [n, 3]; undefined without locate_object
};

// Sums of one branch: numerator sum_n ||M_n (.) (V_hat_n - V*_n)||_F^2, count
// sum_n ||M_n||_1 (the appendix's masked branch loss is numerator / (count + eps_mask),
// computed by the training loop from global sums).
struct BranchSums {
  Tensor numerator;  // rank-0; undefined when the branch does not exist in the variant
  double count = 0;
};
struct GpmLossSums {
  std::array<BranchSums, kNumBranches> branch;  // kBranchLatent, kBranchRobot, kBranchSemantic
};
// lat: mask latent_mask broadcast over the 32 latent dims; rob: action_mask; sem:
// sla_mask per sample, numerator sum_n sla_n ||c_hat_n - c_n||^2, count sum_n sla_n (so
// L_sem is the per-sample squared norm of the paper, averaged over samples); obj:
// object_mask per sample over the 3 coordinates (locate_object only).
GpmLossSums GpmLosses(const GpmOptions& options, const GpmBatch& batch, const GpmForward& f);

class GpmModel {
 public:
  // REQUIRES: options.Validate().ok(). The arena must outlive the model.
  GpmModel(nn::ParameterArena& arena, const GpmOptions& options);
  const GpmOptions& options() const { return options_; }
  // Null for the baseline.
  const lacwm::LacwmModel* world_model() const { return wm_ ? &*wm_ : nullptr; }
  lacwm::LacwmModel* world_model() { return wm_ ? &*wm_ : nullptr; }

  // Training forward with X_tau = (1 - tau) eps + tau X, V* = X - eps.
  GpmForward Forward(const GpmBatch& batch) const;
  // Explicit Euler from X_0 = batch.noise at tau = 0 to tau = 1 in `steps` steps.
  // Returns X_1 [n, 30, W] (standardised units). Inference only: records no tape (except
  // inside a guided step, where a private tape is recorded and consumed) and writes no
  // gradient. Everything that does not depend on X is computed once per call rather than
  // once per step: the VLM context and H^wm (Encode), and each expert block's
  // LayerNorm + K/V projection of H_pol. `guide` (may be null: unguided) applies the
  // real-time-chunking guidance above; its vectors must hold n * 30 * W floats.
  // Agrees with SampleReference to float round-off (unit-tested).
  // REQUIRES: steps >= 1.
  Tensor Sample(const GpmBatch& batch, int steps, const SampleGuide* guide = nullptr) const;
  // The straightforward unguided integration: the expert's layers (nn::PerceiverBlock)
  // run as in training, recomputing the context K/V at every step. Kept as the
  // reference that Sample is tested against. REQUIRES: steps >= 1.
  Tensor SampleReference(const GpmBatch& batch, int steps) const;
  // The object head's answer [n, 3] (standardised) from the VLM context alone, without
  // the expert: what evaluation scores. Records no tape. REQUIRES: locate_object.
  Tensor LocateObject(const GpmBatch& batch) const;

  // Standardisation tables (frozen parameters): per embodiment [3, 32] for the state
  // and the robot action, and [32] for latents. Setters REQUIRE std > 0.
  const float* state_mean(int embodiment) const;
  const float* state_std(int embodiment) const;
  const float* action_mean(int embodiment) const;
  const float* action_std(int embodiment) const;
  const float* latent_mean() const;
  const float* latent_std() const;
  // locate_object only.
  const float* object_mean() const;
  const float* object_std() const;
  void SetStateStatistics(int embodiment, const float* mean, const float* std);
  void SetActionStatistics(int embodiment, const float* mean, const float* std);
  void SetLatentStatistics(const float* mean, const float* std);
  void SetObjectStatistics(const float* mean, const float* std);  // locate_object only

 private:
  struct Context {
    Tensor tokens;      // [n, S, dim]
    Tensor keep;        // [n, 1, S]
    Tensor c_hat;       // [n, sla_dim] or undefined
    Tensor object_hat;  // [n, 3] or undefined
  };
  Context Encode(const GpmBatch& batch) const;
  Tensor Velocity(const Context& ctx, const Tensor& x, const std::vector<float>& tau) const;
  // The expert's parameters (detached views) and the per-call constants of Sample.
  struct ExpertPlan;
  ExpertPlan PlanExpert(const Context& ctx) const;
  // The same function as Velocity, with every tau equal to `tau` and the cached K/V.
  Tensor PlannedVelocity(const ExpertPlan& plan, const Tensor& x, float tau) const;
  float* Row(nn::ParamId id, int row);
  const float* Row(nn::ParamId id, int row) const;

  GpmOptions options_;
  nn::ParameterArena* arena_;
  std::optional<lacwm::LacwmModel> wm_;
  // VLM.
  std::array<nn::PatchEmbed, kNumCameraSlots> patch_;
  std::array<nn::KeypointEncoder, kNumCameraSlots> keypoint_stem_;  // keypoints > 0
  std::array<nn::Linear, kNumCameraSlots> keypoint_token_;
  nn::ParamId words_ = -1, word_pos_ = -1, q_sem_ = -1;
  std::vector<nn::TransformerBlock> vlm_blocks_;
  nn::LayerNorm vlm_norm_;
  nn::Linear sem_head_;
  nn::Linear object_head_;  // locate_object
  // Context fusion.
  nn::Linear wm_proj_, state_proj_;
  nn::LayerNorm wm_norm_;
  // Expert.
  nn::Linear in_proj_, time_fc1_, time_fc2_, out_proj_;
  nn::ParamId step_pos_ = -1;
  std::vector<nn::PerceiverBlock> expert_;
  nn::LayerNorm out_norm_;
  // Standardisation.
  nn::ParamId state_mean_ = -1, state_std_ = -1, action_mean_ = -1, action_std_ = -1,
              latent_mean_ = -1, latent_std_ = -1, object_mean_ = -1, object_std_ = -1;
};

}  // namespace wla3::models::gpm
