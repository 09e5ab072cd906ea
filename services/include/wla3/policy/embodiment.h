// Embodiments the policy service knows: native dimensions, cameras and action limits.
//
// The limits are the G1's joint ranges and gripper widths of the catalogue
// (catalogue/embodiment.h), from which the simulator builds its arms; the service checks
// chunks against them before publishing, and the robot checks them again on receipt
// (docs/topics.md). Pure data, thread-safe.
#pragma once

#include <string>
#include <vector>

namespace wla3::policy {

struct Embodiment {
  std::string name;    // "agibot_g1"
  int state_dim = 0;   // native state coordinates
  int action_dim = 0;  // native action coordinates
  int joint_dims = 0;  // leading action coordinates that are joint angles (rad)
  std::vector<std::string> cameras;
  std::vector<float> low, high;  // per action coordinate, size action_dim
};

// nullptr when `name` is not a known embodiment.
const Embodiment* FindEmbodiment(const std::string& name);
// "agibot_g1" (comma separated when there are several), for messages.
std::string KnownEmbodiments();

}  // namespace wla3::policy
