// Counts of observations in fixed buckets, as Prometheus histograms keep them: bucket i
// counts the values <= upper_bounds[i], and one more bucket counts everything above the
// last bound (+Inf). For latencies that a metrics endpoint exposes.
//
//   Histogram h({1, 2, 5, 10});   // ms
//   h.Observe(3.2);               // counts()[2] == 1
//
// Not thread-safe: guard it with the owner's mutex.
#pragma once

#include <cstdint>
#include <vector>

namespace wla3 {

class Histogram {
 public:
  // REQUIRES: `upper_bounds` finite and strictly increasing (checked).
  explicit Histogram(std::vector<double> upper_bounds);
  // A NaN is not counted (its bucket is undefined); +-Inf land in the first or last bucket.
  void Observe(double value);

  const std::vector<double>& upper_bounds() const { return bounds_; }
  // Per bucket, not cumulative: upper_bounds().size() + 1 entries, the last for +Inf.
  const std::vector<uint64_t>& counts() const { return counts_; }
  uint64_t count() const { return count_; }
  double sum() const { return sum_; }

 private:
  std::vector<double> bounds_;
  std::vector<uint64_t> counts_;
  uint64_t count_ = 0;
  double sum_ = 0;
};

}  // namespace wla3
