// The robot topics of docs/topics.md ("Robot topics"), which the simulated robot
// (robot_client.h) and the scripted expert policy (expert_server.h) speak:
//
//   robot  --Observation-->  rt/wla3/observations    (best effort, keep-last 1)
//   policy --ActionChunk-->  rt/wla3/action_chunks   (reliable, keep-last 1)
//   robot  --EpisodeResult-> rt/wla3/episode_results (reliable, transient-local)
//
// and the scene id by which an observation names its simulated episode.
#pragma once

#include <cstdint>
#include <string>

#include "wla3/common/status.h"
#include "wla3/g1sim/task.h"
#include "wla3/idl/robot_topics.h"

namespace wla3::g1sim {

using idl::kActionChunkTopic;
using idl::kEpisodeResultTopic;
using idl::kObservationTopic;

// "eraser/standard/3": the Observation::scene_id of a simulated episode.
std::string SceneId(Task task, Setting setting, uint64_t seed);
struct SceneRef {
  Task task = Task::kEraser;
  Setting setting = Setting::kStandard;
  uint64_t seed = 0;
};
// Errors: InvalidArgument naming what is wrong (never throws on garbage).
Expected<SceneRef> ParseSceneId(const std::string& scene_id);

}  // namespace wla3::g1sim
