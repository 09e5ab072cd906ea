// The narrow interface between the policy service and what computes its chunks.
//
// The service (engine.h, server.h) owns DDS, queueing, input and output checks and
// timing; a Policy only turns one checked observation into one chunk:
//
//   std::unique_ptr<Policy> p = MakeZeroComputePolicy(ZeroComputeOptions{});
//   ChunkOut out;
//   WLA3_RETURN_IF_ERROR(p->Infer(observation, /*seed=*/7, /*guide=*/nullptr, &out));
//
// Implementations: the GPM (gpm_policy.h: flow integration over a trained checkpoint)
// and the zero-compute policy (zero_policy.h: answers with the current state, so that
// the same loop measures the DDS transport alone; it is a yardstick, never a model).
//
// Thread-safety: Infer() is called from one thread at a time (the service's inference
// thread); metadata() may be called from any thread and never changes after creation.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::policy {

inline constexpr int kHorizonMax = 30;  // rows of ActionChunk::actions
inline constexpr int kDimMax = 32;      // columns (the 32-D action interface)

using ChunkRows = std::array<std::array<float, kDimMax>, kHorizonMax>;
using ChunkMask = std::array<std::array<bool, kDimMax>, kHorizonMax>;

// One camera image of an observation (the fields of wla3_msgs/Image).
struct CameraImage {
  std::string camera;    // "head", "hand_left", "hand_right"
  int height = 0;        // px
  int width = 0;         // px
  std::string encoding;  // "rgb8" or "16UC1"
  std::vector<uint8_t> data;
};

// What the service reads of an observation, copied off the DDS listener thread.
struct Observation {
  uint32_t version = 1;
  std::string robot_id;
  uint64_t episode_id = 0;
  uint64_t seq = 0;
  int64_t stamp_ns = 0;  // the robot's wall clock when taken
  uint32_t step = 0;     // control step within the episode
  std::string embodiment;
  std::string instruction;
  std::vector<CameraImage> images;
  std::vector<float> state;  // native state (G1: 14 joints rad, 2 gripper widths m)
  std::vector<float> extra_state;
  // Simulators only ("task/setting/seed"), empty on real robots. No policy reads it as an
  // input; the service seeds a simulated episode's noise from it (engine.cc).
  std::string scene_id;

  // The rgb8 image of `camera`, or nullptr.
  const CameraImage* FindRgb(const std::string& camera) const;
};

// Camera frames a policy accepts, px per side: the inclusive bounds of an observation's
// rgb8 width and height (each camera may have its own size).
inline constexpr int kMinCameraSize = 8;
inline constexpr int kMaxCameraSize = 2048;

// What a policy serves; published on the metadata topic.
struct PolicyMetadata {
  std::string kind;  // "gpm" or "zero-compute"
  std::string embodiment = "agibot_g1";
  int state_dim = 16;   // native state coordinates read
  int action_dim = 16;  // native action coordinates written
  int horizon = 30;     // rows per chunk, 1..30
  double fps = 30;      // control rate the rows are meant for, Hz
  int flow_steps = 0;   // Euler steps per chunk (0: no integration)
  std::vector<std::string> cameras{"head", "hand_left", "hand_right"};  // rgb8, required
  // The frame size the policy computes at (a GPM's, from its checkpoint). Robots send
  // their cameras' own size: any width and height within kMinCameraSize..kMaxCameraSize
  // is accepted and resized to this one (CheckObservation).
  int image_height = 64;
  int image_width = 64;
  std::string checkpoint_path;
  std::string checkpoint_hash;  // SHA-256 of the file; "" without one
  std::vector<float> state_mean, state_std, action_mean, action_std;  // may be empty
};

// One chunk: `horizon` rows of `action_dim` native actions (zero padded to 30×32).
struct ChunkOut {
  int horizon = 0;
  int action_dim = 0;
  ChunkRows actions{};
  ChunkMask valid{};
  ChunkRows latents{};  // latent actions z; meaningful only when latents_valid
  bool latents_valid = false;
  // Marks [0, horizon) × [0, action_dim) valid and clears everything else of `valid`.
  void SetMask();
};

// Real-time chunking guidance (rtc.h): the part of the robot's previous chunk that is
// not executed yet, re-indexed to the rows of the chunk being computed, with a weight per
// row (1: must equal `target`, 0: free). Rows below `delay_steps` will have been executed
// by the time the new chunk arrives.
struct RtcGuide {
  int delay_steps = 0;
  int rows = 0;  // rows of `target` and `weight` that are meaningful (<= horizon)
  ChunkRows target{};
  std::array<float, kHorizonMax> weight{};
};

class Policy {
 public:
  virtual ~Policy() = default;
  virtual const PolicyMetadata& metadata() const = 0;
  // Computes the chunk for an observation that passed CheckObservation (checks.h).
  // `seed` fixes every random draw (the same observation and seed give the same chunk);
  // `guide` is null unless real-time chunking is on and a previous chunk exists; a policy
  // that applies it sets `*guided` (may be null) to true. Errors: Internal with what failed.
  virtual Status Infer(const Observation& obs, uint64_t seed, const RtcGuide* guide, ChunkOut* out,
                       bool* guided) = 0;
};

}  // namespace wla3::policy
