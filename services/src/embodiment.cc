#include "wla3/policy/embodiment.h"

#include "wla3/catalogue/embodiment.h"

namespace wla3::policy {
namespace {

Embodiment MakeG1() {
  Embodiment e;
  e.name = "agibot_g1";
  e.state_dim = 16;
  e.action_dim = 16;
  e.joint_dims = 14;
  e.cameras.assign(catalogue::kCameraSlotNames,
                   catalogue::kCameraSlotNames + catalogue::kNumCameraSlots);
  // Both arms' joint ranges (rad), then the two gripper widths (m).
  for (int arm = 0; arm < 2; ++arm)
    for (const catalogue::JointRange& r : catalogue::kG1ArmJointRange) {
      e.low.push_back(static_cast<float>(r.low));
      e.high.push_back(static_cast<float>(r.high));
    }
  for (int g = 0; g < 2; ++g) {
    e.low.push_back(0.0f);
    e.high.push_back(static_cast<float>(catalogue::kG1GripperMaxWidth));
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
