#include "wla3/common/histogram.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace wla3 {
namespace {

TEST(Histogram, CountsEachValueInTheFirstBucketWhoseBoundIsAtLeastIt) {
  Histogram h({1, 2, 5});
  for (double v : {0.5, 1.0, 1.5, 2.0, 4.9, 5.0, 5.1, 100.0}) h.Observe(v);
  // <=1: 0.5, 1.0 | <=2: 1.5, 2.0 | <=5: 4.9, 5.0 | +Inf: 5.1, 100
  EXPECT_EQ(h.counts(), (std::vector<uint64_t>{2, 2, 2, 2}));
  EXPECT_EQ(h.count(), 8u);
  EXPECT_DOUBLE_EQ(h.sum(), 0.5 + 1 + 1.5 + 2 + 4.9 + 5 + 5.1 + 100);
}

TEST(Histogram, IgnoresNanAndPutsInfinitiesAtTheEnds) {
  Histogram h({1, 2});
  h.Observe(std::nan(""));
  h.Observe(-std::numeric_limits<double>::infinity());
  h.Observe(std::numeric_limits<double>::infinity());
  EXPECT_EQ(h.counts(), (std::vector<uint64_t>{1, 0, 1}));
  EXPECT_EQ(h.count(), 2u);
}

TEST(HistogramDeathTest, RefusesBoundsThatDoNotIncrease) {
  EXPECT_DEATH(Histogram({1, 1}), "increase strictly");
  EXPECT_DEATH(Histogram({1, std::numeric_limits<double>::infinity()}), "not finite");
}

}  // namespace
}  // namespace wla3
