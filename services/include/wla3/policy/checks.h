// Input checks (is this observation something the policy can answer?) and output checks
// (may this chunk be sent to a robot?). Pure functions, thread-safe.
//
//   if (auto bad = CheckObservation(obs, policy.metadata())) -> error status for the robot
//   if (auto bad = CheckChunk(chunk, obs.state, limits))     -> rejection, not published
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "wla3/policy/embodiment.h"
#include "wla3/policy/policy.h"

namespace wla3::policy {

// Why an observation or a chunk was refused: a stable code (documented in docs/policy.md,
// carried on the status topic) and a detail for people.
struct Problem {
  std::string code;
  std::string detail;
};

// Codes: bad_version, unknown_embodiment (not the policy's), bad_state_size,
// non_finite_state, missing_camera (a required rgb8 camera absent), wrong_image_size
// (height or width outside kMinCameraSize..kMaxCameraSize, or data size not
// height*width*3). A camera of any size within the bounds is accepted: the policy resizes
// it to its own input size.
std::optional<Problem> CheckObservation(const Observation& obs, const PolicyMetadata& meta);

struct OutputLimits {
  std::vector<float> low, high;  // per action coordinate; size action_dim
  int joint_dims = 0;            // leading coordinates the jump checks apply to
  // Largest |row 0 - current state| of a joint, rad. REQUIRES: > 0. Default: 0.6
  double max_jump = 0.6;
  // Largest change of a joint between consecutive rows, rad. REQUIRES: > 0. Default: 0.3
  double max_step_jump = 0.3;
  double tolerance = 1e-4;  // allowed excess beyond a limit
  // Values beyond a limit by at most this fraction of the coordinate's range are clamped
  // to the limit (ClampToLimits) rather than rejected: a flow-matching head trained on
  // demos that sit at a limit (a fully open gripper) scatters its samples around it, and
  // saturating a command at its limit is what a robot's driver does anyway. Further out
  // means a broken model or normalisation, and CheckChunk rejects it. REQUIRES: >= 0.
  // Default: 0.5.
  double clamp_margin = 1.0;
};

// Clamps every valid, finite action coordinate that lies beyond its limit by no more than
// limits.clamp_margin x (high - low) to that limit. Returns how many values it changed.
// Non-finite values and values further out are left for CheckChunk to reject.
int ClampToLimits(ChunkOut* chunk, const OutputLimits& limits);

// Codes: malformed (horizon/action_dim/mask), non_finite, out_of_limits (beyond a limit
// by more than the tolerance: run ClampToLimits first), jump.
// `state` is the observation's native state (its leading joint_dims entries are read).
std::optional<Problem> CheckChunk(const ChunkOut& chunk, const std::vector<float>& state,
                                  const OutputLimits& limits, int expected_action_dim);

}  // namespace wla3::policy
