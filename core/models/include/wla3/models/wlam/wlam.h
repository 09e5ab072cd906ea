// WLAM: the World Latent Action Model (paper §3.1 and Appendix A; DESIGN.md §6).
//
//   WlamOptions o = WlamOptions::Preset("tiny").value();
//   nn::ParameterArena arena(seed);
//   WlamModel model(arena, o);
//   TransitionBatch b(o, n);            // fill images, state, masks (dataset code)
//   EncoderOutput e = model.Encode(b);  // g [n, dim], mu and log_sigma [n, 32]
//   Tensor z = tensor::Reparameterize(e.mu, e.Logvar(), b.NoiseTensor());
//   DecoderOutput d = model.Decode(b, z);
//   LossTerms l = ReconstructionLosses(o, b, d);  // losses.h
//
// Encoder tokens (one sequence per transition (t, t+h)):
//   [CLS] | profile | state(t) | state(t+h) | per camera s = 0..2: patches at t,
//   patches at t+h, change token
// Every camera slot has its own patch embedding (modality-specific tokens); the two
// endpoints add a learned endpoint embedding; the state token is a linear map of the
// 32-D padded state and its validity mask. A camera's change token is a linear map of
// its frame change t -> t+h and of its magnitude, averaged over kFrameChangeCell-pixel
// cells (PooledFrameChange). Tokens of a stream that is absent from the source or dropped by
// cross-modal dropout are blocked in attention (keep mask), so the [CLS] output g never
// depends on them. mu = W_mu g, log sigma = W_sigma g.
//
// Decoder tokens: z | profile | state(t) | camera s patches at t, every token shifted by
// a linear map of z. The decoder always receives every recorded initial-state modality
// (no dropout on its side). Heads reconstruct the endpoint t+h: pixels (as a residual
// on the patches at t), optical flow t -> t+h, the same flow averaged over each patch
// (in units of its spread), depth at t+h, and the state at t+h (as a residual on the
// state at t).
//
// Camera slots are fixed: 0 = head (the primary view), 1 = hand_left, 2 = hand_right.
// The state is the 32-D padded native state of docs/wlam.md (g1 in dims 0..21, UMI in
// 22..29), already standardised by the caller.
//
// Thread-safety: Encode/Decode may run concurrently on distinct threads only when no
// tape records (NoGradGuard); the arena is read-only for them.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "wla3/catalogue/embodiment.h"
#include "wla3/common/status.h"
#include "wla3/nn/attention.h"
#include "wla3/nn/embedding.h"
#include "wla3/nn/layers.h"
#include "wla3/nn/parameter_arena.h"
#include "wla3/tensor/ops.h"

namespace wla3::models::wlam {

using tensor::Tensor;

inline constexpr int kStateDim = 32;
inline constexpr int kLatentDim = 32;
// Camera slots and embodiment profiles (catalogue/embodiment.h).
using catalogue::CameraSlot;
using catalogue::EmbodimentIndex;
using catalogue::kCameraSlotNames;
using catalogue::kNumCameraSlots;
using catalogue::kNumEmbodiments;

// Which recorded streams a variant may use (paper Table 5).
enum class InputVariant {
  kPrimary,  // the primary (head) camera only; no wrist views, no state
  kCameras,  // every camera, no embodiment state
  kFull,     // every camera and the embodiment state
};
std::string InputVariantName(InputVariant v);
Expected<InputVariant> ParseInputVariant(const std::string& name);

struct WlamOptions {
  // Camera frames are image_size x image_size RGB. REQUIRES: divisible by patch.
  int64_t image_size = 32;
  int64_t patch = 8;
  // Token width; g has this width (paper: 1024). REQUIRES: divisible by num_heads.
  int64_t dim = 64;
  int num_heads = 4;
  int encoder_layers = 2;
  int decoder_layers = 2;
  int64_t mlp_ratio = 4;
  InputVariant inputs = InputVariant::kFull;
  // The largest endpoint offset h the model keeps state-change statistics for (one row
  // per h in 1..max_offset, WlamModel::state_change_std). The wlam stage sets it to its
  // h_max; a checkpoint whose config names none has one row. REQUIRES: >= 1.
  int max_offset = 1;

  // tiny (dim 64, 2+2 layers), small (dim 256, 3+2 layers), paper (dim 1024, 12+4).
  static Expected<WlamOptions> Preset(const std::string& name);
  Status Validate() const;
  // Identifies the architecture in checkpoints (nn::SaveCheckpoint's model_config).
  std::string ConfigString() const;
  static Expected<WlamOptions> FromConfigString(const std::string& config);
  int64_t patches_per_camera() const { return (image_size / patch) * (image_size / patch); }
  // Width of a camera's change-token input (PooledFrameChange): 6 channels per cell.
  int64_t change_token_inputs() const;
  bool CameraUsed(int slot) const { return inputs != InputVariant::kPrimary || slot == 0; }
  bool StateUsed() const { return inputs == InputVariant::kFull; }
};

// A batch of n transitions (s_t, s_{t+h}) in host memory, filled by the dataset code.
// Per-sample modality masks let families with different streams share one batch.
struct TransitionBatch {
  TransitionBatch(const WlamOptions& options, int64_t n);
  int64_t n = 0;
  int64_t image_size = 0;
  // Per slot: [n, 3, H, W] RGB in [0, 1] at t and at t+h (zeros where not recorded).
  std::array<std::vector<float>, kNumCameraSlots> image0, image1;
  // Per slot: [n, 1, H, W] depth at t+h in metres; [n, 2, H, W] flow t -> t+h in units
  // of kFlowUnitPixels.
  std::array<std::vector<float>, kNumCameraSlots> depth1, flow;
  // Per slot: [n, P, 2] the flow averaged over each patch (P patches in raster order,
  // dx then dy), divided by WlamModel::flow_patch_rms of the sample's embodiment and
  // camera: the coarse flow target. At 32 px a human hand moves the mean flow of a
  // patch by ~0.05 px a step; in units of 4 px its squared error is ~1e-4, far below
  // what the optimiser notices beside the state term, and the latent would not carry
  // it. In units of its own spread it is O(1), as the state change is.
  std::array<std::vector<float>, kNumCameraSlots> flow_patch;
  // Per slot: [n] 1 where the stream is recorded (camera / depth / flow target).
  std::array<std::vector<float>, kNumCameraSlots> camera_recorded, depth_recorded, flow_recorded;
  // Per slot: [n] 1 where the encoder sees the camera (recorded and not dropped).
  std::array<std::vector<float>, kNumCameraSlots> camera_input;
  // [n, 32] standardised state at t and t+h; [n, 32] 1 on the dims the embodiment has.
  std::vector<float> state0, state1, state_dims;
  // [n, 32] the change s_{t+h} - s_t in units of the change's own spread
  // (WlamModel::state_change_std): the state-branch target, and an encoder input. The
  // paper reconstructs embodiment-state changes; in units of the state's spread a
  // one-step change is ~1e-2, cheaper to guess than to encode, and the latent would
  // not carry it.
  std::vector<float> state_change;
  // [n] 1 where state is recorded; [n] 1 where the encoder sees it.
  std::vector<float> state_recorded, state_input;
  std::vector<int64_t> profile;  // [n] EmbodimentIndex
  std::vector<float> noise;      // [n, 32] standard normal (reparameterisation)

  // Sets camera_input / state_input to the recorded streams the variant uses (the
  // complete transition: what annotation uses).
  void InputAllRecorded(const WlamOptions& options);
  Tensor NoiseTensor() const;
};

// The encoder's frame difference x_{t+h} - x_t is multiplied by this before its patch
// embedding: one-step differences are ~0.1 of the [0, 1] intensity range where they
// are non-zero, this brings them to the range of a frame.
inline constexpr float kFrameChangeGain = 8.0f;

// The frame-change token averages the amplified change over square cells of this many
// pixels. REQUIRES (WlamOptions::Validate): image_size divisible by it.
inline constexpr int kFrameChangeCell = 4;

// The change token's input, per sample [6, H/c, W/c] flattened (c = kFrameChangeCell):
// channels 0..2 the mean over each cell of d = kFrameChangeGain (x1 - x0), channels
// 3..5 the mean of |d|, from frames [n, 3, H, W] (H = W = image_size). The signed mean
// of a moving edge cancels within a cell; its magnitude says where something moves.
std::vector<float> PooledFrameChange(const std::vector<float>& image0,
                                     const std::vector<float>& image1, int64_t n,
                                     int64_t image_size);

// WlamModel::flow_patch_rms holds one value per embodiment profile and camera slot, at
// this index.
inline constexpr int kNumFlowPatchStats = kNumEmbodiments * kNumCameraSlots;
inline int FlowPatchStatIndex(int profile, int slot) { return profile * kNumCameraSlots + slot; }

// One flow unit is this many pixels (keeps flow targets O(1) at 32-64 px frames).
inline constexpr float kFlowUnitPixels = 4.0f;

struct EncoderOutput {
  Tensor g;          // [n, dim]: the [CLS] output, the transition feature
  Tensor mu;         // [n, 32]: posterior mean, z-bar
  Tensor log_sigma;  // [n, 32]
  Tensor Logvar() const { return tensor::Scale(log_sigma, 2.0f); }
};

struct DecoderOutput {
  // Per slot: [n, P, 3 p p] pixels at t+h, [n, P, 2 p p] flow, [n, P, p p] depth, in
  // tensor::Patchify's layout.
  std::array<Tensor, kNumCameraSlots> pixels, flow, depth;
  // Per slot: [n, P, 2] the patch-mean flow (TransitionBatch::flow_patch).
  std::array<Tensor, kNumCameraSlots> flow_patch;
  Tensor state;  // [n, 32] the standardised change s_{t+h} - s_t (TransitionBatch::state_change)
};

class WlamModel {
 public:
  // Registers every parameter under "wlam." in `arena`, which must outlive the model.
  // REQUIRES: options.Validate().ok().
  WlamModel(nn::ParameterArena& arena, const WlamOptions& options);
  const WlamOptions& options() const { return options_; }

  // Encodes each transition from the streams marked in camera_input / state_input
  // (cameras or state the variant does not use are never read).
  EncoderOutput Encode(const TransitionBatch& batch) const;
  // Decodes z [n, 32] given every recorded initial-state modality of `batch`.
  DecoderOutput Decode(const TransitionBatch& batch, const Tensor& z) const;

  // The state standardisation (raw - mean) / std the dataset applies, kept in the
  // arena as frozen parameters "wlam.norm.state_mean" / ".state_std" [32] so that it
  // travels with every checkpoint (the optimiser never changes them).
  const float* state_mean() const;
  const float* state_std() const;
  // REQUIRES: both of kStateDim floats, std > 0.
  void SetStateStatistics(const float* mean, const float* std);
  // The raw spread per dim of the h-step change s_{t+h} - s_t, for h = 1..max_offset:
  // "wlam.norm.state_change_std" [max_offset x 32], row h - 1 (frozen, in every
  // checkpoint); TransitionBatch::state_change of an h-step transition divides by row
  // h - 1, so an annotation at h = 1 sees the change in the units of one-step changes.
  // A checkpoint written before offsets were sampled has one row: the spread of its one
  // training offset, which annotation then used for h = 1 as well.
  // REQUIRES: 1 <= h <= options().max_offset.
  const float* state_change_std(int h) const;
  // REQUIRES: as above; kStateDim floats, each > 0.
  void SetStateChangeStatistics(int h, const float* change_std);
  // The root mean square in pixels of the patch-mean training flow per embodiment and
  // camera, "wlam.norm.flow_patch_rms" [kNumFlowPatchStats] (at FlowPatchStatIndex,
  // frozen, in every checkpoint); TransitionBatch::flow_patch divides by it.
  const float* flow_patch_rms() const;
  // REQUIRES: kNumFlowPatchStats floats, each > 0.
  void SetFlowPatchStatistics(const float* rms);

 private:
  Tensor Images(const std::vector<float>& data, int64_t n) const;  // [n, 3, H, W]
  Tensor ProfileTokens(const nn::ParamId table, const std::vector<int64_t>& profile) const;
  Tensor StateToken(const nn::Linear& proj, const std::vector<float>& state,
                    const std::vector<float>& dims, int64_t n) const;

  WlamOptions options_;
  nn::ParameterArena* arena_;
  nn::ParamId state_mean_ = -1, state_std_ = -1, state_change_std_ = -1, flow_patch_rms_ = -1;
  // Encoder.
  nn::ParamId cls_ = -1, enc_profile_ = -1, endpoint_ = -1;
  std::array<nn::PatchEmbed, kNumCameraSlots> enc_patch_;
  nn::Linear enc_state_;
  // The change between the endpoints, embedded on its own and added to the t+h token
  // (see Encode).
  std::array<nn::PatchEmbed, kNumCameraSlots> enc_patch_change_;
  nn::Linear enc_state_change_;
  // Per camera: the frame-change token, a linear map of PooledFrameChange.
  std::array<nn::Linear, kNumCameraSlots> enc_change_token_;
  std::vector<nn::TransformerBlock> enc_blocks_;
  nn::LayerNorm enc_norm_;
  nn::Linear mu_head_, log_sigma_head_;
  // Decoder.
  nn::ParamId dec_profile_ = -1;
  std::array<nn::PatchEmbed, kNumCameraSlots> dec_patch_;
  nn::Linear dec_state_, z_token_, z_shift_;
  std::vector<nn::TransformerBlock> dec_blocks_;
  nn::LayerNorm dec_norm_;
  nn::Linear pixel_head_, flow_head_, flow_patch_head_, depth_head_, state_head_;
};

}  // namespace wla3::models::wlam
