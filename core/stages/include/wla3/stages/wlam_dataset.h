// The WLAM data pipeline: recorded episodes (docs/data-format.md) in memory, as
// per-sample modality masks and padded, standardised state, ready to fill
// models::wlam::TransitionBatch (docs/wlam.md, "Data").
//
//   WLA3_ASSIGN_OR_RETURN(WlamDataset ds, WlamDataset::Load(dir, {.flow_h = 2}));
//   ds.Fill(ds.episodes()[e], t, h, model, &batch, i);
//
// State layout of the 32-D padded vector (one block per embodiment, so every dim has
// one physical meaning): g1 joints 0..13, gripper widths 14..15, left/right tool
// positions 16..21; UMI gripper width 22, tool position 23..25, orientation 26..29.
// The human family has no state. Cameras go to the model's fixed slots (head,
// hand_left, hand_right); depth (g1) and DIS flow targets t -> t+flow_h are computed
// once at load and kept in memory.
//
// Thread-safety: a loaded dataset is immutable; Fill may run on several threads.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/data/episode.h"
#include "wla3/models/wlam/dropout.h"
#include "wla3/models/wlam/wlam.h"

namespace wla3::stages {

namespace wlam = models::wlam;

struct WlamDatasetOptions {
  // Endpoint offset of the cached flow targets; 0: no flow targets. Default: 0.
  int flow_h = 0;
  // Families to load ("g1", "human", "umi"); empty: all. Default: all.
  std::vector<std::string> families;
  // At most this many episodes (sorted by file name); 0: all. Default: 0.
  int max_episodes = 0;
  // Skip partial recordings (a demonstration's first steps, docs/data-format.md).
  // Default: keep them.
  bool whole_only = false;
  // Skip the probe's test episodes (ProbeSplitOf(seed, m) == kTest, probe_split.h), so
  // pre-training never sees a frame the probe is scored on; 0: keep every episode.
  int exclude_probe_test_mod = 0;
};

inline constexpr int kProbeActionDim = 16;  // g1: 14 joint + 2 gripper target changes

struct WlamEpisode {
  std::string path;
  data::EpisodeAttributes attrs;
  int profile = 0;  // wlam::EmbodimentIndex
  int steps = 0;
  // Per camera slot: steps x S x S x 3 RGB (empty where not recorded).
  std::array<std::vector<uint8_t>, wlam::kNumCameraSlots> images;
  // Per slot: steps x S x S depth in mm (empty where not recorded).
  std::array<std::vector<uint16_t>, wlam::kNumCameraSlots> depth;
  // Per slot: (steps - flow_h) x S x S x 2 DIS flow t -> t + flow_h, in 1/256 px.
  std::array<std::vector<int16_t>, wlam::kNumCameraSlots> flow;
  std::vector<float> state;       // steps x 32 raw padded state (empty: no state)
  std::vector<float> state_dims;  // 32: 1 on the dims this embodiment has
  std::vector<uint8_t> labels;    // steps primitive labels (empty: none)
  // steps x 16: native action minus the current native state (the commanded change),
  // g1 only (empty otherwise).
  std::vector<float> action_change;

  bool HasCamera(int slot) const { return !images[static_cast<size_t>(slot)].empty(); }
  bool HasState() const { return !state.empty(); }
  // The streams of this episode that `options` uses.
  wlam::StreamMask Streams(const wlam::WlamOptions& options) const;
};

class WlamDataset {
 public:
  // Reads every *.h5 episode of `dir`. Errors: NotFound (no episodes), the reader's
  // errors with the file named, InvalidArgument when frames differ in size between
  // episodes.
  static Expected<WlamDataset> Load(const std::string& dir, const WlamDatasetOptions& options);
  // Episodes built in memory (tests); computes flow targets like Load.
  static Expected<WlamDataset> FromEpisodes(std::vector<WlamEpisode> episodes, int image_size,
                                            const WlamDatasetOptions& options);

  const std::vector<WlamEpisode>& episodes() const { return episodes_; }
  int image_size() const { return image_size_; }
  int flow_h() const { return options_.flow_h; }
  // Episodes Load skipped as the probe's test episodes (exclude_probe_test_mod).
  int held_out() const { return held_out_; }
  // Per-dim mean and std of the raw padded state over every recorded step (std 1 and
  // mean 0 on dims nobody records; std at least 1e-3).
  void StateStatistics(float* mean, float* std) const;
  // Per-dim root mean square of the raw h-step change s_{t+h} - s_t over every recorded
  // transition (1 on dims nobody records). At least 1e-2 x the state's std of that dim
  // (`state_std`), so a dim that barely moves is not amplified into noise.
  void StateChangeStatistics(int h, const float* state_std, float* change_std) const;
  // Per embodiment profile and camera slot (kNumFlowPatchStats, at FlowPatchStatIndex):
  // the root mean square in pixels of the cached flow averaged over
  // each `patch` x `patch` patch. At least 1e-3 px, so a camera that never sees motion
  // is not amplified into noise; 1 where no episode records that camera.
  // REQUIRES: flow_h() > 0, image_size() % patch == 0.
  void FlowPatchStatistics(int patch, float* rms) const;

  // Writes transition (t, t + h) of `ep` into row i of `batch`: frames, targets, the
  // state standardised with the model's statistics, the patch-mean flow in units of the
  // model's flow_patch_rms, masks of what is recorded (inputs
  // set to everything recorded that the model uses; callers apply dropout after). Flow
  // targets are filled only when h == flow_h(). REQUIRES: 0 <= t, t + h < ep.steps.
  void Fill(const WlamEpisode& ep, int t, int h, const wlam::WlamModel& model,
            wlam::TransitionBatch* batch, int64_t i) const;

 private:
  Status Finish();
  WlamDatasetOptions options_;
  int image_size_ = 0;
  int held_out_ = 0;
  std::vector<WlamEpisode> episodes_;
};

// Converts an episode file's streams to a WlamEpisode (no flow yet).
Expected<WlamEpisode> ReadWlamEpisode(const std::string& path);

}  // namespace wla3::stages
