#include "wla3/policy/observation_sample.h"

#include "wla3/idl/robot_time.h"

namespace wla3::policy {

Observation FromSample(const wla3_msgs::msg::Observation& s) {
  Observation o;
  o.version = s.version();
  o.robot_id = s.robot_id();
  o.episode_id = s.episode_id();
  o.seq = s.seq();
  o.stamp_ns = idl::NanosFromTime(s.stamp());
  o.step = s.step();
  o.embodiment = s.embodiment();
  o.instruction = s.instruction();
  o.images.reserve(s.images().size());
  for (const wla3_msgs::msg::Image& im : s.images()) {
    CameraImage c;
    c.camera = im.camera();
    c.height = static_cast<int>(im.height());
    c.width = static_cast<int>(im.width());
    c.encoding = im.encoding();
    c.data = im.data();
    o.images.push_back(std::move(c));
  }
  o.state = s.state();
  o.extra_state = s.extra_state();
  o.scene_id = s.scene_id();
  return o;
}

}  // namespace wla3::policy
