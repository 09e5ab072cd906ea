#include "wla3/policy/embodiment.h"

namespace wla3::policy {
namespace {

Embodiment MakeG1() {
  Embodiment e;
  e.name = "agibot_g1";
  e.state_dim = 16;
  e.action_dim = 16;
  e.joint_dims = 14;
  e.cameras = {"head", "hand_left", "hand_right"};
  // One arm's seven joint ranges (rad), the same for left and right (scene.cc builds both
  // arms from one template and mirrors only the home pose), then two gripper widths (m).
  const float arm_low[7] = {-3.0f, -1.7f, -2.9f, -2.7f, -2.9f, -2.6f, -2.9f};
  const float arm_high[7] = {1.2f, 1.7f, 2.9f, 0.05f, 2.9f, 2.6f, 2.9f};
  for (int arm = 0; arm < 2; ++arm)
    for (int j = 0; j < 7; ++j) {
      e.low.push_back(arm_low[j]);
      e.high.push_back(arm_high[j]);
    }
  for (int g = 0; g < 2; ++g) {
    e.low.push_back(0.0f);
    e.high.push_back(0.08f);
  }
  return e;
}

}  // namespace

const Embodiment* FindEmbodiment(const std::string& name) {
  static const Embodiment g1 = MakeG1();
  if (name == g1.name) return &g1;
  return nullptr;
}

std::string KnownEmbodiments() { return "agibot_g1"; }

}  // namespace wla3::policy
