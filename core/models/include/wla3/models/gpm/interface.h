// The GPM's policy interface: the chunk length, the widths of the latent, action and
// state vectors every embodiment is padded into, and each embodiment's native width.
// The model (gpm.h), its data (data.h) and inference (inference.h) all speak these
// sizes; they sit apart so that none of the three includes another for them.
#pragma once

#include <string>

namespace wla3::models::gpm {

inline constexpr int kChunkSteps = 30;      // H_act = T = 30 control steps
inline constexpr int kLatentDim = 32;       // d_z
inline constexpr int kActionDim = 32;       // the robot-action interface
inline constexpr int kPolicyStateDim = 32;  // r_pol

// Native action dimension d_e of an embodiment profile ("agibot_g1" 16, "umi_gripper"
// 8, "human_hand" 0), or -1 when unknown.
int NativeActionDim(const std::string& embodiment);
// Native state dimension of an embodiment profile (16, 8, 0), or -1 when unknown.
int NativeStateDim(const std::string& embodiment);

}  // namespace wla3::models::gpm
