#include "wla3/models/wlam/dropout.h"

#include <gtest/gtest.h>

namespace wla3::models::wlam {
namespace {

TEST(WlamDropout, KeepsAtLeastOneRecordedStreamAndNeverAnUnrecordedOne) {
  tensor::Rng rng(3);
  int dropped_something = 0;
  for (int pattern = 1; pattern < 16; ++pattern) {
    StreamMask recorded;
    for (int s = 0; s < kNumCameraSlots; ++s) recorded.camera[s] = (pattern >> s) & 1;
    recorded.state = (pattern >> 3) & 1;
    for (float p : {0.3f, 0.5f, 0.9f, 1.0f}) {
      for (int trial = 0; trial < 200; ++trial) {
        StreamMask m = SampleStreamMask(recorded, p, rng);
        ASSERT_GE(m.kept(), 1);
        for (int s = 0; s < kNumCameraSlots; ++s) ASSERT_TRUE(!m.camera[s] || recorded.camera[s]);
        ASSERT_TRUE(!m.state || recorded.state);
        if (m.kept() < recorded.kept()) ++dropped_something;
      }
    }
  }
  EXPECT_GT(dropped_something, 1000);  // it does drop
}

TEST(WlamDropout, ZeroProbabilityKeepsEverythingRecorded) {
  tensor::Rng rng(1);
  StreamMask recorded;
  recorded.camera = {true, false, true};
  recorded.state = true;
  for (int trial = 0; trial < 50; ++trial) {
    StreamMask m = SampleStreamMask(recorded, 0.0f, rng);
    EXPECT_EQ(m.kept(), 3);
  }
}

TEST(WlamDropout, DrawsArePureFunctionsOfTheSeed) {
  StreamMask recorded;
  recorded.camera = {true, true, true};
  recorded.state = true;
  for (uint64_t seed = 0; seed < 20; ++seed) {
    tensor::Rng a(seed), b(seed);
    StreamMask ma = SampleStreamMask(recorded, 0.5f, a), mb = SampleStreamMask(recorded, 0.5f, b);
    EXPECT_EQ(ma.camera, mb.camera);
    EXPECT_EQ(ma.state, mb.state);
  }
}

TEST(WlamDropout, ApplyWritesOneMaskForTheTransitionAndOnlyRecordedStreams) {
  WlamOptions o;
  TransitionBatch b(o, 2);
  b.camera_recorded[0] = {1, 1};
  b.camera_recorded[1] = {0, 1};
  b.state_recorded = {1, 0};
  StreamMask m;
  m.camera = {true, true, false};
  m.state = true;
  ApplyStreamMask(m, 0, &b);
  ApplyStreamMask(m, 1, &b);
  EXPECT_EQ(b.camera_input[0], (std::vector<float>{1, 1}));
  EXPECT_EQ(b.camera_input[1], (std::vector<float>{0, 1}));
  EXPECT_EQ(b.camera_input[2], (std::vector<float>{0, 0}));
  EXPECT_EQ(b.state_input, (std::vector<float>{1, 0}));
}

}  // namespace
}  // namespace wla3::models::wlam
