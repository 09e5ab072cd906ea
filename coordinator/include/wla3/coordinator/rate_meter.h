// The progress rate a user sees beside the bar (`wla3 watch`, the dashboard): units per
// second over the last `window_ms` of reports, (newest step - oldest step) / (time
// between them). Reports arrive in bursts (the ranks of a stage that shares its
// episodes report a moment apart), so a rate from consecutive reports swings by orders
// of magnitude and the ETA with it; over a window it is the average the ETA needs.
//
//   RateMeter m;            // 10 s window
//   m.Add(now_ms, step);    // on every progress report
//   double per_s = m.rate();  // 0 until two reports at different times
//
// Not thread-safe (the scheduler's lock guards it).
#pragma once

#include <cstdint>
#include <deque>
#include <utility>

namespace wla3::coordinator {

class RateMeter {
 public:
  explicit RateMeter(int64_t window_ms = 10000) : window_ms_(window_ms) {}

  // A report: `step` units done at `now_ms`. A step below the last one (a resumed attempt
  // that went back to its checkpoint) starts the window again.
  void Add(int64_t now_ms, int64_t step) {
    if (!samples_.empty() && (step < samples_.back().second || now_ms < samples_.back().first))
      samples_.clear();
    samples_.emplace_back(now_ms, step);
    // Keep one sample at or before the window's start, so the rate spans the whole window.
    while (samples_.size() > 2 && samples_[1].first <= now_ms - window_ms_) samples_.pop_front();
  }

  double rate() const {
    if (samples_.size() < 2) return 0;
    const auto& [t0, s0] = samples_.front();
    const auto& [t1, s1] = samples_.back();
    return t1 > t0 ? double(s1 - s0) * 1000.0 / double(t1 - t0) : 0;
  }

 private:
  int64_t window_ms_;
  std::deque<std::pair<int64_t, int64_t>> samples_;  // (ms, step), oldest first
};

}  // namespace wla3::coordinator
