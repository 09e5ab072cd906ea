#include "wla3/policy/rtc.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace wla3::policy {

std::array<float, kHorizonMax> RtcWeights(int rows, int delay_steps) {
  std::array<float, kHorizonMax> w{};
  rows = std::clamp(rows, 0, kHorizonMax);
  const int d = std::max(delay_steps, 0);
  const double e1 = std::exp(1.0) - 1.0;
  for (int i = 0; i < rows; ++i) {
    if (i < d) {
      w[i] = 1.0f;
    } else {
      const double c = static_cast<double>(rows - i) / static_cast<double>(rows - d + 1);
      w[i] = static_cast<float>(c * (std::exp(c) - 1.0) / e1);
    }
  }
  return w;
}

bool MakeRtcGuide(const ChunkOut& prev, uint32_t prev_obs_step, uint32_t step, int delay_steps,
                  RtcGuide* guide) {
  if (step < prev_obs_step) return false;
  const int offset = static_cast<int>(step - prev_obs_step);
  const int rows = prev.horizon - offset;
  if (rows <= 0) return false;
  *guide = RtcGuide{};
  guide->delay_steps = std::min(delay_steps, rows);
  guide->rows = rows;
  for (int i = 0; i < rows; ++i) guide->target[i] = prev.actions[offset + i];
  guide->weight = RtcWeights(rows, guide->delay_steps);
  return true;
}

void BlendGuide(const RtcGuide& guide, ChunkOut* out) {
  const int rows = std::min(guide.rows, out->horizon);
  for (int i = 0; i < rows; ++i) {
    const float w = guide.weight[i];
    for (int j = 0; j < out->action_dim; ++j)
      out->actions[i][j] = w * guide.target[i][j] + (1.0f - w) * out->actions[i][j];
  }
}

void DelayEstimator::Add(double service_ms) {
  recent_.push_back(service_ms);
  while (static_cast<int>(recent_.size()) > window_) recent_.pop_front();
}

int DelayEstimator::Steps() const {
  if (recent_.empty()) return initial_steps_;
  std::vector<double> v(recent_.begin(), recent_.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(std::ceil(0.9 * v.size())) - 1);
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return std::max(0, static_cast<int>(std::ceil(v[k] * fps_ / 1000.0)));
}

}  // namespace wla3::policy
