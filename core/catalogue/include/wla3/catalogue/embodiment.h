// The embodiments wla3 knows, written once (the episode attribute `embodiment`,
// docs/data-format.md):
//
//   int e = catalogue::EmbodimentIndex("agibot_g1");   // 0; -1 when unknown
//   int s = catalogue::CameraSlot("hand_left");        // 1; -1 when unknown
//   catalogue::kG1ArmJointRange[3].high                // the elbow's upper limit, rad
//
// Models index their per-embodiment tokens and per-camera embeddings by these numbers,
// so the orders below are part of every checkpoint: append, never reorder.
//
// Pure data; thread-safe.
#pragma once

#include <string_view>

namespace wla3::catalogue {

// Camera slots: the head camera (the primary view) and the two wrist cameras.
inline constexpr int kNumCameraSlots = 3;
inline constexpr const char* kCameraSlotNames[kNumCameraSlots] = {"head", "hand_left",
                                                                  "hand_right"};
// The slot of a camera name, or -1.
int CameraSlot(std::string_view camera);

// Embodiment profiles, as episodes name them (EpisodeAttributes::embodiment).
inline constexpr int kNumEmbodiments = 3;
inline constexpr const char* kEmbodimentNames[kNumEmbodiments] = {"agibot_g1", "human_hand",
                                                                  "umi_gripper"};
// The index of a profile name, or -1.
int EmbodimentIndex(std::string_view embodiment);

// The simulated G1's arm: seven revolute joints per arm (shoulder pitch, roll, yaw,
// elbow, forearm roll, wrist pitch, wrist roll), the same ranges for both arms (the
// simulator builds both from one template and mirrors only the home pose).
struct JointRange {
  double low = 0, high = 0;  // rad
};
inline constexpr int kG1ArmJoints = 7;
inline constexpr JointRange kG1ArmJointRange[kG1ArmJoints] = {
    {-3.0, 1.2}, {-1.7, 1.7}, {-2.9, 2.9}, {-2.7, 0.05}, {-2.9, 2.9}, {-2.6, 2.6}, {-2.9, 2.9}};
// Each parallel-gripper finger slides this far (m); a gripper's width is both fingers'.
inline constexpr double kG1FingerTravel = 0.04;
inline constexpr double kG1GripperMaxWidth = 2 * kG1FingerTravel;

}  // namespace wla3::catalogue
