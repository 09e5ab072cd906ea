#include "wla3/policy/checks.h"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace wla3::policy {

const CameraImage* Observation::FindRgb(const std::string& camera) const {
  for (const CameraImage& im : images)
    if (im.camera == camera && im.encoding == "rgb8") return &im;
  return nullptr;
}

void ChunkOut::SetMask() {
  for (int i = 0; i < kHorizonMax; ++i)
    for (int j = 0; j < kDimMax; ++j) valid[i][j] = i < horizon && j < action_dim;
}

std::optional<Problem> CheckObservation(const Observation& obs, const PolicyMetadata& meta) {
  if (obs.version != 1)
    return Problem{"bad_version", "observation version " + std::to_string(obs.version) +
                                      " (this service reads version 1)"};
  if (obs.embodiment != meta.embodiment)
    return Problem{"unknown_embodiment", "embodiment '" + obs.embodiment.substr(0, 64) +
                                             "'; this policy serves '" + meta.embodiment + "'"};
  if (static_cast<int>(obs.state.size()) != meta.state_dim)
    return Problem{"bad_state_size", "state has " + std::to_string(obs.state.size()) + " values; " +
                                         meta.embodiment + " has " +
                                         std::to_string(meta.state_dim)};
  for (size_t i = 0; i < obs.state.size(); ++i)
    if (!std::isfinite(obs.state[i]))
      return Problem{"non_finite_state",
                     "state[" + std::to_string(i) + "] is " + std::to_string(obs.state[i])};
  for (const std::string& cam : meta.cameras) {
    const CameraImage* im = obs.FindRgb(cam);
    if (im == nullptr) return Problem{"missing_camera", "no rgb8 image from camera '" + cam + "'"};
    // Any size a real camera has is resized to the model's own (meta.image_*); only
    // sizes no camera has are refused.
    if (im->height < kMinCameraSize || im->height > kMaxCameraSize || im->width < kMinCameraSize ||
        im->width > kMaxCameraSize)
      return Problem{"wrong_image_size", "camera '" + cam + "' is " + std::to_string(im->width) +
                                             "x" + std::to_string(im->height) +
                                             "; the policy takes widths and heights of " +
                                             std::to_string(kMinCameraSize) + ".." +
                                             std::to_string(kMaxCameraSize) + " px"};
    const size_t want = static_cast<size_t>(im->height) * static_cast<size_t>(im->width) * 3;
    if (im->data.size() != want)
      return Problem{"wrong_image_size",
                     "camera '" + cam + "' carries " + std::to_string(im->data.size()) +
                         " bytes; rgb8 at that size is " + std::to_string(want)};
  }
  return std::nullopt;
}

int ClampToLimits(ChunkOut* c, const OutputLimits& limits) {
  const int dims = std::min({c->action_dim, kDimMax, static_cast<int>(limits.low.size()),
                             static_cast<int>(limits.high.size())});
  const int rows = std::min(c->horizon, kHorizonMax);
  int clamped = 0;
  for (int j = 0; j < dims; ++j) {
    const float low = limits.low[j], high = limits.high[j];
    const float margin = static_cast<float>(limits.clamp_margin) * (high - low);
    for (int i = 0; i < rows; ++i) {
      float& a = c->actions[i][j];
      if (!std::isfinite(a)) continue;
      if (a < low && a >= low - margin) {
        a = low;
        ++clamped;
      } else if (a > high && a <= high + margin) {
        a = high;
        ++clamped;
      }
    }
  }
  return clamped;
}

std::optional<Problem> CheckChunk(const ChunkOut& c, const std::vector<float>& state,
                                  const OutputLimits& limits, int expected_action_dim) {
  if (c.horizon < 1 || c.horizon > kHorizonMax || c.action_dim != expected_action_dim ||
      static_cast<int>(limits.low.size()) < c.action_dim ||
      static_cast<int>(limits.high.size()) < c.action_dim)
    return Problem{"malformed", "horizon " + std::to_string(c.horizon) + ", action_dim " +
                                    std::to_string(c.action_dim) + " (expected " +
                                    std::to_string(expected_action_dim) + ")"};
  for (int i = 0; i < kHorizonMax; ++i)
    for (int j = 0; j < kDimMax; ++j)
      if (c.valid[i][j] != (i < c.horizon && j < c.action_dim))
        return Problem{"malformed", "valid mask wrong at row " + std::to_string(i) + ", column " +
                                        std::to_string(j)};
  for (int i = 0; i < c.horizon; ++i)
    for (int j = 0; j < c.action_dim; ++j)
      if (!std::isfinite(c.actions[i][j]))
        return Problem{"non_finite", "action[" + std::to_string(i) + "][" + std::to_string(j) +
                                         "] is " + std::to_string(c.actions[i][j])};
  for (int i = 0; i < c.horizon; ++i)
    for (int j = 0; j < c.action_dim; ++j) {
      const float a = c.actions[i][j];
      if (a < limits.low[j] - limits.tolerance || a > limits.high[j] + limits.tolerance) {
        std::ostringstream s;
        s << "action[" << i << "][" << j << "] = " << a << " outside [" << limits.low[j] << ", "
          << limits.high[j] << "]";
        return Problem{"out_of_limits", s.str()};
      }
    }
  const int joints = std::min<int>(limits.joint_dims, c.action_dim);
  for (int j = 0; j < joints && j < static_cast<int>(state.size()); ++j) {
    const double d = std::fabs(static_cast<double>(c.actions[0][j]) - state[j]);
    if (d > limits.max_jump) {
      std::ostringstream s;
      s << "joint " << j << ": first action " << c.actions[0][j] << " is " << d
        << " rad from the current state " << state[j] << " (max " << limits.max_jump << ")";
      return Problem{"jump", s.str()};
    }
  }
  for (int i = 1; i < c.horizon; ++i)
    for (int j = 0; j < joints; ++j) {
      const double d = std::fabs(static_cast<double>(c.actions[i][j]) - c.actions[i - 1][j]);
      if (d > limits.max_step_jump) {
        std::ostringstream s;
        s << "joint " << j << " moves " << d << " rad between rows " << i - 1 << " and " << i
          << " (max " << limits.max_step_jump << ")";
        return Problem{"jump", s.str()};
      }
    }
  return std::nullopt;
}

}  // namespace wla3::policy
