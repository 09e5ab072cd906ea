// Real-time chunking: the soft mask, re-indexing the previous chunk, the delay estimate.
#include "wla3/policy/rtc.h"

#include <gtest/gtest.h>

#include <cmath>

namespace wla3::policy {
namespace {

TEST(RtcWeights, OneDuringTheDelayThenFallingToZeroAtThePreviousChunksEnd) {
  const auto w = RtcWeights(20, 4);
  for (int i = 0; i < 4; ++i) EXPECT_FLOAT_EQ(w[i], 1.0f);
  for (int i = 5; i < 20; ++i) {
    EXPECT_LT(w[i], w[i - 1]) << i;
    EXPECT_GT(w[i], 0.0f) << i;
  }
  EXPECT_LT(w[4], 1.0f);
  for (int i = 20; i < 30; ++i) EXPECT_EQ(w[i], 0.0f);
  // c = 1 at the first free row would give weight 1: the formula's c_d = R-d / (R-d+1).
  EXPECT_NEAR(w[4], (16.0 / 17.0) * (std::exp(16.0 / 17.0) - 1) / (std::exp(1.0) - 1), 1e-6);
  const auto none = RtcWeights(0, 3);
  for (float x : none) EXPECT_EQ(x, 0.0f);
}

TEST(MakeRtcGuide, ReindexesTheRowsStillAheadOfTheRobot) {
  ChunkOut prev;
  prev.horizon = 30;
  prev.action_dim = 16;
  for (int i = 0; i < 30; ++i) prev.actions[i][0] = static_cast<float>(i);
  RtcGuide g;
  ASSERT_TRUE(MakeRtcGuide(prev, /*prev_obs_step=*/100, /*step=*/112, /*delay=*/3, &g));
  EXPECT_EQ(g.rows, 18);
  EXPECT_EQ(g.delay_steps, 3);
  EXPECT_FLOAT_EQ(g.target[0][0], 12.0f);
  EXPECT_FLOAT_EQ(g.target[17][0], 29.0f);
  EXPECT_FALSE(MakeRtcGuide(prev, 100, 130, 3, &g));  // the previous chunk is used up
  EXPECT_FALSE(MakeRtcGuide(prev, 100, 99, 3, &g));   // an older observation
  ASSERT_TRUE(MakeRtcGuide(prev, 100, 128, 5, &g));
  EXPECT_EQ(g.delay_steps, 2);  // never more than the rows left
}

TEST(BlendGuide, MixesByWeightOnTheValidCoordinates) {
  RtcGuide g;
  g.rows = 2;
  g.weight[0] = 1.0f;
  g.weight[1] = 0.25f;
  g.target[0][0] = 4.0f;
  g.target[1][0] = 4.0f;
  ChunkOut c;
  c.horizon = 30;
  c.action_dim = 16;
  c.actions[2][0] = 8.0f;
  BlendGuide(g, &c);
  EXPECT_FLOAT_EQ(c.actions[0][0], 4.0f);
  EXPECT_FLOAT_EQ(c.actions[1][0], 1.0f);
  EXPECT_FLOAT_EQ(c.actions[2][0], 8.0f);
}

TEST(DelayEstimator, NinetiethPercentileRoundedUpToControlSteps) {
  DelayEstimator d(30.0, 10, 2);
  EXPECT_EQ(d.Steps(), 2);
  for (int i = 0; i < 9; ++i) d.Add(10.0);  // 0.3 steps
  d.Add(200.0);                             // one outlier of 6 steps
  EXPECT_EQ(d.Steps(), 1);
  for (int i = 0; i < 10; ++i) d.Add(70.0);  // 2.1 steps
  EXPECT_EQ(d.Steps(), 3);
}

}  // namespace
}  // namespace wla3::policy
