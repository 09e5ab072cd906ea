#include "wla3/catalogue/embodiment.h"

#include <gtest/gtest.h>

#include <string>

namespace wla3::catalogue {
namespace {

TEST(Catalogue, EveryNameMapsToItsIndexAndUnknownNamesToMinusOne) {
  for (int e = 0; e < kNumEmbodiments; ++e) EXPECT_EQ(EmbodimentIndex(kEmbodimentNames[e]), e);
  for (int s = 0; s < kNumCameraSlots; ++s) EXPECT_EQ(CameraSlot(kCameraSlotNames[s]), s);
  // The orders are part of every checkpoint (per-embodiment tokens, per-camera weights).
  EXPECT_EQ(EmbodimentIndex("agibot_g1"), 0);
  EXPECT_EQ(EmbodimentIndex("human_hand"), 1);
  EXPECT_EQ(EmbodimentIndex("umi_gripper"), 2);
  EXPECT_EQ(CameraSlot("head"), 0);
  EXPECT_EQ(CameraSlot("hand_left"), 1);
  EXPECT_EQ(CameraSlot("hand_right"), 2);
  for (const char* bad : {"", "g1", "AGIBOT_G1", "agibot_g1 ", "wrist"}) {
    EXPECT_EQ(EmbodimentIndex(bad), -1) << bad;
    EXPECT_EQ(CameraSlot(bad), -1) << bad;
  }
  EXPECT_EQ(EmbodimentIndex(std::string("agibot_g1\0x", 11)), -1);
}

TEST(Catalogue, G1RangesAreNonEmptyAndContainTheZeroPose) {
  for (const JointRange& r : kG1ArmJointRange) {
    EXPECT_LT(r.low, r.high);
    EXPECT_LE(r.low, 0.0);
    EXPECT_GE(r.high, 0.0);
  }
  EXPECT_DOUBLE_EQ(kG1GripperMaxWidth, 2 * kG1FingerTravel);
}

}  // namespace
}  // namespace wla3::catalogue
