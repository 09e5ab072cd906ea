#include "wla3/g1sim/robot_topics.h"

namespace wla3::g1sim {

std::string SceneId(Task task, Setting setting, uint64_t seed) {
  return std::string(TaskName(task)) + "/" + std::string(SettingName(setting)) + "/" +
         std::to_string(seed);
}

Expected<SceneRef> ParseSceneId(const std::string& id) {
  const size_t a = id.find('/');
  const size_t b = a == std::string::npos ? a : id.find('/', a + 1);
  if (b == std::string::npos || id.find('/', b + 1) != std::string::npos)
    return Status::InvalidArgument("scene_id '" + id.substr(0, 80) + "' is not task/setting/seed");
  SceneRef r;
  WLA3_ASSIGN_OR_RETURN(r.task, ParseTask(id.substr(0, a)));
  WLA3_ASSIGN_OR_RETURN(r.setting, ParseSetting(id.substr(a + 1, b - a - 1)));
  const std::string seed = id.substr(b + 1);
  if (seed.empty() || seed.size() > 19 || seed.find_first_not_of("0123456789") != std::string::npos)
    return Status::InvalidArgument("scene_id '" + id.substr(0, 80) + "': bad seed");
  r.seed = std::stoull(seed);
  return r;
}

}  // namespace wla3::g1sim
