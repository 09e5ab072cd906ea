#include "wla3/common/histogram.h"

#include <algorithm>
#include <cmath>

#include "wla3/common/check.h"

namespace wla3 {

Histogram::Histogram(std::vector<double> upper_bounds) : bounds_(std::move(upper_bounds)) {
  for (size_t i = 0; i < bounds_.size(); ++i) {
    WLA3_CHECK(std::isfinite(bounds_[i])) << "Histogram: bound " << i << " is not finite";
    WLA3_CHECK(i == 0 || bounds_[i] > bounds_[i - 1])
        << "Histogram: bounds must increase strictly, bound " << i << " = " << bounds_[i];
  }
  counts_.assign(bounds_.size() + 1, 0);
}

void Histogram::Observe(double value) {
  if (std::isnan(value)) return;
  const size_t bucket =
      size_t(std::lower_bound(bounds_.begin(), bounds_.end(), value) - bounds_.begin());
  ++counts_[bucket];
  ++count_;
  sum_ += value;
}

}  // namespace wla3
