// GPM inference: a trained generalist policy (gpm_post, or gpm_mid) answering one
// observation with one 30-step chunk (paper §3.2 "Kinematics", DESIGN.md §9).
//
//   WLA3_ASSIGN_OR_RETURN(std::unique_ptr<GpmPolicy> policy,
//                         GpmPolicy::Load("<artifacts>/gpm_post/policy.ckpt"));
//   PolicyObservation obs;
//   obs.embodiment = "agibot_g1";
//   obs.instruction = "put the eraser on the shelf";
//   obs.state = {...16 floats: 14 arm joints (rad), 2 gripper widths (m)...};
//   obs.images.push_back({"head", 240, 320, rgb_bytes});   // any size: resized inside
//   WLA3_ASSIGN_OR_RETURN(PolicyChunk chunk, policy->Predict(obs, {.flow_steps = 10,
//                                                                  .seed = obs_seq}));
//   // chunk.native: 30 x 16 G1 joint/gripper targets, ready to execute.
//
// What Predict does: the VLM encodes the current images and instruction; the frozen
// LAC-WM (variants with it) gives its causal first-frame features H^wm of the same
// observation and instruction; the LARA expert integrates its velocity field with
// `flow_steps` explicit Euler steps from Gaussian noise X_0 ~ N(0, s^2 I) (s:
// InferenceOptions::noise_scale, 1 by default) at tau = 0 to
// tau = 1: X_{i+1} = X_i + (1 / N) F(X_i, r_pol, H_pol, i / N). The result is the joint
// chunk [latent chunk ; robot chunk] (30 x 64; 30 x 32 robot-only for the baseline and
// +LAC-WM variants, whose `latents` are then empty). The robot half is mapped back
// from the policy's standardised interface to native units.
//
// Embodiments and their native vectors (the leading coordinates of the 32-D state and
// action interfaces; the rest are zero and masked):
//   agibot_g1    state 16: 14 arm joint positions (rad; left j1..j7, right j1..j7), 2
//                gripper widths (m); action 16: the same layout, as position targets.
//   umi_gripper  state 8: gripper width (m), tool position xyz (m), orientation wxyz;
//                action 8: the target pose of the next control step, same layout.
//   human_hand   state 0 (the policy condition is all zeros); action 0: the chunk
//                has latents only and an all-zero mask.
//
// Cost: the observation (VLM, H^wm, the expert's context K/V) is encoded once per call;
// each Euler step runs only the expert's query side, with no autodiff tape (gpm.h
// GpmModel::Sample). Ops use the compute core's intra-op threads (tensor/threading.h,
// set by the caller); at this model size one thread per inference is usually fastest
// on a shared host (docs/benchmarks.md "policy").
//
// Determinism: the output depends only on (checkpoint, observation, options):
// the initial noise is tensor::NormalNoise seeded by options.seed, nothing else is
// random, and no dropout runs at inference. Repeated calls agree to float round-off
// (observed differences ~1e-6 of the values); the compute core does not promise
// bitwise-equal results between calls, so compare chunks with a tolerance.
//
// Errors (Status): Load refuses a missing, truncated or corrupt file and a checkpoint
// of another kind (wlam, lacwm, regress, ...) with a message naming the kind it found;
// Predict refuses an unknown embodiment, a state of the wrong length, non-finite state,
// an image whose byte count is not height * width * 3, options out of range, and RTC
// guidance of the wrong shape or with non-finite values. A
// camera the policy was not trained with is ignored; a camera it expects but that is
// missing is left out of attention (the model was trained with absent cameras too).
//
// Thread-safety: Predict is const and keeps no state between calls; it records no tape
// of the caller's (guided steps use a private one on the calling thread). Call it from
// one thread at a time per GpmPolicy (the policy service runs inference on one thread);
// distinct GpmPolicy objects may run concurrently.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/models/frame_crop.h"
#include "wla3/models/gpm/interface.h"

namespace wla3::models::gpm {

struct PolicyImage {
  std::string camera;  // "head", "hand_left" or "hand_right"
  int height = 0;
  int width = 0;
  std::vector<uint8_t> rgb;  // height x width x 3, row-major, top row first
};

struct PolicyObservation {
  std::string embodiment;    // "agibot_g1", "umi_gripper" or "human_hand"
  std::string instruction;   // English; unknown words map to the unknown token
  std::vector<float> state;  // native state, NativeStateDim(embodiment) floats
  std::vector<PolicyImage> images;
};

// Real-time chunking (Black et al. 2025) as guided inpainting. A robot executes the
// previous chunk while this one is computed; `target` is the part of that chunk the
// robot has not executed yet, re-indexed so that row i is the action for the same
// control step as row i of the new chunk, and `weight` says how strongly each row must
// follow it (RTC's soft mask: 1 for the rows executed during inference, decaying over
// the rest of the overlap, 0 beyond it). The guidance acts inside the Euler integration
// (gpm.h SampleGuide: at each step the velocity is corrected so that the predicted
// clean chunk X + (1 - tau) v moves toward the target on the weighted rows, through the
// expert's Jacobian, with the gain clipped at max_guidance), so the rows after the
// guided prefix continue smoothly from it. Only the robot half is guided (the valid
// coordinates of the embodiment, in standardised units); the latent half follows
// through the coupling. Costs one extra backward pass through the expert per step.
// An empty `weight` (no previous chunk) leaves Predict exactly unguided.
struct RtcGuidance {
  // weight.size() rows of the embodiment's d_e native actions, row-major.
  // REQUIRES: target.size() == weight.size() * NativeActionDim(embodiment), finite.
  std::vector<float> target;
  // Per row, in [0, 1]. REQUIRES: weight.size() <= 30. Default: empty (unguided).
  std::vector<float> weight;
  // beta, the largest guidance gain. REQUIRES: 0 < max_guidance <= 100. Default: 5, the
  // value of the RTC paper.
  float max_guidance = 5.0f;
  bool active() const { return !weight.empty(); }
};

struct InferenceOptions {
  // Euler steps of the flow integration. REQUIRES: 1 <= flow_steps <= 1000. Default: 10.
  int flow_steps = 10;
  // Seed of the initial Gaussian noise. Default: 0.
  uint64_t seed = 0;
  // Scale s of the initial noise, X_0 ~ N(0, s^2 I): 1 samples the distribution the
  // policy was trained to match; below 1 the chunk moves towards the flow's mode (less
  // variety between chunks, as a lower temperature does), 0 integrates from X_0 = 0, a
  // deterministic chunk. REQUIRES: 0 <= noise_scale <= 2. Default: 1.
  float noise_scale = 1.0f;
  // Real-time-chunking guidance. Default: none.
  RtcGuidance rtc{};
  // Checks everything but the target's width (which depends on the embodiment: Predict).
  Status Validate() const;
};

struct PolicyChunk {
  int steps = kChunkSteps;
  // steps x 32 latent actions z (the latent branch), empty for variants without LARA.
  std::vector<float> latents;
  // steps x 32 robot-action interface in native units; coordinates >= action_dim are 0.
  std::vector<float> actions;
  // 32 entries: 1 on the valid robot coordinates (the leading action_dim), else 0.
  std::vector<uint8_t> valid;
  int action_dim = 0;  // d_e of the observation's embodiment
  // steps x action_dim: only the valid coordinates, native units (what a robot executes).
  std::vector<float> native;
};

// What a loaded checkpoint is.
struct PolicyInfo {
  std::string kind;                  // "gpm_post" or "gpm_mid"
  std::string variant;               // "baseline", "lacwm", "lara" or "full"
  int image_size = 0;                // frames are resized to image_size x image_size
  FrameCrop head_crop;               // after the head camera's frame is cropped to this
  std::vector<std::string> cameras;  // the camera slots the VLM reads
  bool has_latents = false;          // the variant predicts the latent branch
  int vocabulary_size = 0;           // instruction words, pad and unknown included
  int64_t num_parameters = 0;
  int64_t trained_steps = 0;
};

class GpmPolicy {
 public:
  // Loads a checkpoint written by the gpm_post or gpm_mid stage. Errors: NotFound,
  // Corruption (the checkpoint library's checks), FailedPrecondition for a checkpoint of
  // another kind ("... is a 'lacwm' checkpoint; a policy needs gpm_post or gpm_mid").
  static Expected<std::unique_ptr<GpmPolicy>> Load(const std::string& checkpoint_path);
  ~GpmPolicy();

  // One chunk for one observation (see the file comment).
  Expected<PolicyChunk> Predict(const PolicyObservation& observation,
                                const InferenceOptions& options) const;
  const PolicyInfo& info() const;

  struct Impl;
  explicit GpmPolicy(std::unique_ptr<Impl> impl);

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace wla3::models::gpm
