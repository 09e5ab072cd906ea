// Input and output checks of the policy service.
#include "wla3/policy/checks.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "test_util.h"

namespace wla3::policy {
namespace {

PolicyMetadata G1Meta() {
  PolicyMetadata m;
  m.kind = "test";
  return m;
}

OutputLimits G1Limits() {
  OutputLimits l;
  const Embodiment* e = FindEmbodiment("agibot_g1");
  l.low = e->low;
  l.high = e->high;
  l.joint_dims = e->joint_dims;
  return l;
}

ChunkOut Hold(const Observation& o) {
  ChunkOut c;
  c.horizon = 30;
  c.action_dim = 16;
  for (int i = 0; i < 30; ++i)
    for (int j = 0; j < 16; ++j) c.actions[i][j] = o.state[j];
  c.SetMask();
  return c;
}

// Real cameras do not change size for a policy: every size within the bounds is
// accepted whatever the model's own input size, square or not, one per camera.
TEST(CheckObservation, AcceptsAnyCameraSizeWithinTheBounds) {
  const PolicyMetadata m = G1Meta();
  for (const auto& [h, w] : std::vector<std::pair<int, int>>{
           {32, 32}, {kMinCameraSize, kMinCameraSize}, {48, 80}, {kMaxCameraSize, 16}}) {
    Observation o = test::GoodObservation("a", 1);
    o.images[0].height = h;
    o.images[0].width = w;
    o.images[0].data.assign(static_cast<size_t>(h) * static_cast<size_t>(w) * 3, 7);
    EXPECT_FALSE(CheckObservation(o, m).has_value()) << h << "x" << w;
  }
}

TEST(CheckObservation, AcceptsAGoodObservationAndNamesEachProblem) {
  const PolicyMetadata m = G1Meta();
  EXPECT_FALSE(CheckObservation(test::GoodObservation("a", 1), m).has_value());
  Observation o = test::GoodObservation("a", 1);
  o.images[2].data.pop_back();  // hand_left rgb8 one byte short
  auto p = CheckObservation(o, m);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->code, "wrong_image_size");
  o = test::GoodObservation("a", 1);
  o.images[0].height = o.images[0].width = kMinCameraSize - 1;  // head: smaller than any camera
  o.images[0].data.assign(static_cast<size_t>(3 * (kMinCameraSize - 1) * (kMinCameraSize - 1)), 1);
  p = CheckObservation(o, m);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->code, "wrong_image_size");
  EXPECT_NE(p->detail.find("head"), std::string::npos);
  o = test::GoodObservation("a", 1);
  o.images[2].width = kMaxCameraSize + 1;  // hand_left: wider than the bound
  o.images[2].data.assign(static_cast<size_t>(3 * (kMaxCameraSize + 1) * o.images[2].height), 1);
  EXPECT_EQ(CheckObservation(o, m)->code, "wrong_image_size");
  o = test::GoodObservation("a", 1);
  o.images[0].encoding = "bgr8";  // head has no rgb8 image any more
  p = CheckObservation(o, m);
  ASSERT_TRUE(p.has_value());
  EXPECT_EQ(p->code, "missing_camera");
  EXPECT_NE(p->detail.find("head"), std::string::npos);
  o = test::GoodObservation("a", 1);
  o.state.pop_back();
  EXPECT_EQ(CheckObservation(o, m)->code, "bad_state_size");
  o = test::GoodObservation("a", 1);
  o.state[0] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(CheckObservation(o, m)->code, "non_finite_state");
  o = test::GoodObservation("a", 1);
  o.version = 2;
  EXPECT_EQ(CheckObservation(o, m)->code, "bad_version");
}

TEST(CheckChunk, AcceptsAHoldAndRefusesEachKindOfBadChunk) {
  const Observation o = test::GoodObservation("a", 1);
  const OutputLimits l = G1Limits();
  EXPECT_FALSE(CheckChunk(Hold(o), o.state, l, 16).has_value());
  ChunkOut c = Hold(o);
  c.valid[3][20] = true;
  EXPECT_EQ(CheckChunk(c, o.state, l, 16)->code, "malformed");
  c = Hold(o);
  c.action_dim = 14;
  c.SetMask();
  EXPECT_EQ(CheckChunk(c, o.state, l, 16)->code, "malformed");
  c = Hold(o);
  c.actions[29][13] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(CheckChunk(c, o.state, l, 16)->code, "non_finite");
  c = Hold(o);
  c.actions[7][3] = 0.2f;  // j4 of the left arm: limit 0.05 rad
  for (int i = 8; i < 30; ++i) c.actions[i][3] = 0.2f;
  EXPECT_EQ(CheckChunk(c, o.state, l, 16)->code, "out_of_limits");  // unclamped
  c = Hold(o);
  c.actions[0][8] += 0.7f;
  EXPECT_EQ(CheckChunk(c, o.state, l, 16)->code, "jump");
  // Grippers are bounded by their limits only (they may open or close within one row).
  c = Hold(o);
  for (int i = 0; i < 30; ++i) c.actions[i][14] = i % 2 ? 0.0f : 0.08f;
  EXPECT_FALSE(CheckChunk(c, o.state, l, 16).has_value());
  // Padding beyond the valid coordinates is not read.
  c = Hold(o);
  c.actions[0][31] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(CheckChunk(c, o.state, l, 16).has_value());
}

TEST(ClampToLimits, SaturatesSmallExcessesAndLeavesGrossOnesForTheCheck) {
  const Observation o = test::GoodObservation("a", 1);
  const OutputLimits l = G1Limits();  // gripper 14: [0, 0.08] m, so the margin is 0.08
  ChunkOut c = Hold(o);
  c.actions[0][14] = 0.0948f;  // a flow sample scattered past a fully open gripper
  c.actions[5][15] = -0.05f;
  c.actions[9][14] = 0.2f;  // 0.12 beyond: more than the margin
  c.actions[2][13] = std::numeric_limits<float>::quiet_NaN();
  c.actions[0][31] = 99.0f;  // padding, not a valid coordinate
  EXPECT_EQ(ClampToLimits(&c, l), 2);
  EXPECT_FLOAT_EQ(c.actions[0][14], 0.08f);
  EXPECT_FLOAT_EQ(c.actions[5][15], 0.0f);
  EXPECT_FLOAT_EQ(c.actions[9][14], 0.2f);
  EXPECT_TRUE(std::isnan(c.actions[2][13]));
  EXPECT_FLOAT_EQ(c.actions[0][31], 99.0f);
  auto problem = CheckChunk(c, o.state, l, 16);
  ASSERT_TRUE(problem.has_value());
  EXPECT_EQ(problem->code, "non_finite");
  c.actions[2][13] = o.state[13];
  problem = CheckChunk(c, o.state, l, 16);
  ASSERT_TRUE(problem.has_value());
  EXPECT_EQ(problem->code, "out_of_limits");
  EXPECT_NE(problem->detail.find("action[9][14]"), std::string::npos) << problem->detail;
  // A clamped chunk passes the check.
  c.actions[9][14] = 0.1f;
  EXPECT_EQ(ClampToLimits(&c, l), 1);
  EXPECT_FALSE(CheckChunk(c, o.state, l, 16).has_value());
  // Margin 0: nothing is clamped.
  OutputLimits strict = l;
  strict.clamp_margin = 0;
  ChunkOut d = Hold(o);
  d.actions[0][14] = 0.0948f;
  EXPECT_EQ(ClampToLimits(&d, strict), 0);
  EXPECT_EQ(CheckChunk(d, o.state, strict, 16)->code, "out_of_limits");
}

}  // namespace
}  // namespace wla3::policy
