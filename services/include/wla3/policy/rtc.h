// Real-time chunking (RTC, Black et al. 2025): a new chunk is computed while the robot
// still executes the previous one, so its first rows should agree with what the robot
// will be doing when it arrives and blend smoothly into the new plan afterwards.
//
// The guide re-indexes the not-yet-executed rows of the previous chunk onto the rows of
// the new one (row i of the new chunk is the action for step obs_step + i) and weighs
// them with RTC's soft mask:
//   w_i = 1                                  for i < d      (executed during inference)
//   w_i = c_i (e^{c_i} - 1) / (e - 1),  c_i = (R - i) / (R - d + 1)   for d <= i < R
//   w_i = 0                                  for i >= R     (beyond the previous chunk)
// with d the estimated inference delay in control steps and R the rows of the previous
// chunk still ahead of the robot. A flow policy applies the guide inside its Euler
// integration (inpainting of the predicted clean chunk); BlendGuide() is the same mask
// applied to a finished chunk, for policies without integration.
//
// Pure functions and a small estimator; thread-compatible (one owner).
#pragma once

#include <array>
#include <cstdint>
#include <deque>

#include "wla3/policy/policy.h"

namespace wla3::policy {

// The soft mask above for `rows` rows (R) and delay d; entries from `rows` on are 0.
// REQUIRES: 0 <= rows <= 30, d >= 0.
std::array<float, kHorizonMax> RtcWeights(int rows, int delay_steps);

// The guide for an observation at `step`, from the previous chunk `prev` that answered
// the observation at `prev_obs_step` of the same episode. False (no guide) when none of
// the previous rows lies at or after `step`.
bool MakeRtcGuide(const ChunkOut& prev, uint32_t prev_obs_step, uint32_t step, int delay_steps,
                  RtcGuide* guide);

// out = w * target + (1 - w) * out on the valid coordinates of the guided rows.
void BlendGuide(const RtcGuide& guide, ChunkOut* out);

// Estimates the inference delay in control steps from recent observation-to-chunk times:
// the 90th percentile of the last `window` samples, rounded up at `fps`. Before any
// sample: `initial_steps`.
class DelayEstimator {
 public:
  explicit DelayEstimator(double fps, int window = 32, int initial_steps = 1)
      : fps_(fps), window_(window), initial_steps_(initial_steps) {}
  void Add(double service_ms);
  int Steps() const;

 private:
  double fps_;
  int window_;
  int initial_steps_;
  std::deque<double> recent_;
};

}  // namespace wla3::policy
