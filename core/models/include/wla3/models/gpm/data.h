// From episodes in memory to GPM and LAC-WM samples: the embodiment interfaces, the
// data mixture and the masks (paper §3.2 "Kinematics", Appendix B "State and Action
// Interfaces"; DESIGN.md §6-§7). No file I/O here: core/stages reads episode and
// annotation files into PolicyEpisode; tests build them in memory.
//
// Interfaces (leading coordinates of the 32-D vectors; the rest zero and masked):
//   agibot_g1    state 16 = 14 arm joints + 2 gripper widths; action 16 = the recorded
//                joint and gripper position targets.
//   umi_gripper  state 8 = [width, tool xyz, orientation wxyz]; action 8 = that pose at
//                the next control step (UMI records no commands: the demonstrated next
//                pose is the action; the last step has none).
//   human_hand   no state (r_pol = 0) and no action: latent branch only.
// Data mixture: robot and UMI samples feed both branches, human samples the latent
// branch only with a zero state, whatever their files contain.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/tokenizer.h"
#include "wla3/models/lacwm/lacwm.h"

namespace wla3::models::gpm {

struct PolicyEpisode {
  std::string path;
  std::string embodiment;  // profile name; EmbodimentIndex must know it
  std::string instruction;
  std::string task;
  int64_t seed = 0;     // the episode's scene seed (held-out splits use it)
  bool success = true;  // the recording reached its goal
  bool partial = false;  // the recording is a demonstration's first steps (stopped by request)
  // > 0: an expert takeover's recording, from this step of a policy's episode (DAgger
  // data, docs/data-format.md `takeover_step`); 0: a demonstration from the scene's start.
  int64_t takeover_step = 0;
  int steps = 0;
  int image_size = 0;  // frames below are image_size x image_size
  // Per camera slot: steps x S x S x 3 RGB (empty where not recorded).
  std::array<std::vector<uint8_t>, kNumCameraSlots> images;
  std::vector<float> state;    // steps x NativeStateDim, native units (empty: none)
  std::vector<float> actions;  // steps x NativeActionDim (UMI: steps - 1 valid rows)
  int action_steps = 0;        // rows of `actions` that exist
  // steps x 3: the object's world position (m) where the recording has it, else empty;
  // the target of GpmOptions::locate_object.
  std::vector<float> object_position;
  // From the annotation: transitions x 32 z_bar and transitions x sla_dim c_seg
  // (empty when not annotated).
  std::vector<float> latents;
  std::vector<float> c_seg;
  int transitions = 0;
  int sla_dim = 0;

  int embodiment_index() const { return EmbodimentIndex(embodiment); }
  bool HasCamera(int slot) const { return !images[static_cast<size_t>(slot)].empty(); }
  // Head when recorded, else the first recorded slot (UMI's gripper camera).
  int PrimarySlot() const;
};

// Sets `ep.actions` for UMI from its state (next pose) and for g1 from the recorded
// targets concatenated as [joint 14, gripper 2]; human: none. Also drops the state of
// human episodes. Call once after loading.
void DeriveInterfaces(PolicyEpisode* ep);

// Area-average (downscale) or nearest (upscale) resize of an RGB frame to S x S.
void ResizeRgb(const uint8_t* src, int height, int width, int size, uint8_t* dst);

// What is subtracted from native action coordinate j of `embodiment` before it is
// standardised, for a chunk requested at native state `state` (NativeStateDim values,
// or null where there is none): state[j] where relative_actions makes j relative
// (IsRelativeActionCoordinate), else 0. Training targets, inference outputs, guidance and
// the open-loop baselines all go through it, so they share one convention.
float ActionOrigin(const GpmOptions& options, int embodiment, const float* state, int j);

// Per-embodiment state/action and latent statistics over every step of `episodes`,
// written into the model's frozen standardisation tables (std floor 1e-3; dims an
// embodiment lacks keep mean 0, std 1); with locate_object, the object position's too. With
// relative_actions, the action statistics are over every (t, k) pair a chunk trains on: of a_{t+k}
// - s_t for a relative coordinate, of a_{t+k} for an absolute one.
void SetStatistics(const std::vector<PolicyEpisode>& episodes, GpmModel* model);
// Latent statistics for LAC-WM, the same way.
void SetLatentStatistics(const std::vector<PolicyEpisode>& episodes, lacwm::LacwmModel* model);

// Row i of `batch` for step t of `ep`: images, words, standardised r_pol (zero for
// human), the 30-step latent and robot chunks from t with their masks (steps past the
// episode or the annotation are masked out), the SLA target c_seg[t], the standardised
// object position at t (locate_object; masked where not recorded), and tau and noise
// from `seed`. REQUIRES: 0 <= t < ep.steps.
void FillGpmSample(const GpmModel& model, const Tokenizer& tokenizer, const PolicyEpisode& ep,
                   int t, uint64_t seed, GpmBatch* batch, int64_t i);

// Row i of a LAC-WM batch for step t: primary frame t, frames t+1..t+H_v, standardised
// latent chunk z_bar[t..t+H_v-1], words, the condition mode, tau and noise from `seed`.
// REQUIRES: t + H_v < ep.steps and t + H_v <= ep.transitions.
void FillLacwmSample(const lacwm::LacwmModel& model, const Tokenizer& tokenizer,
                     const PolicyEpisode& ep, int t, uint64_t seed, lacwm::LacwmBatch* batch,
                     int64_t i);

// Frame t of slot s as [3, S, S] floats in [0, 1] at `dst`.
void FrameToChw(const PolicyEpisode& ep, int slot, int t, float* dst);

}  // namespace wla3::models::gpm
