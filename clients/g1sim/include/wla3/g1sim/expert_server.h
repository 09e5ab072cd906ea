// The scripted expert as a DDS policy (ServeExpert): it answers each observation on the
// robot topics (robot_topics.h) with a chunk of the expert's plan for the scene the
// observation names, planned once per episode, so a robot client can be tested, and its
// takeovers recorded, against a policy that succeeds.
//
// Fast DDS types stay in the .cc files; callers pass a Participant.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>

#include "wla3/common/status.h"
#include "wla3/g1sim/robot_topics.h"

namespace wla3::dds {
class Participant;
}

namespace wla3::g1sim {

struct ExpertServeOptions {
  double noise = 1.0;   // expert noise (as in `record`). Default: 1
  int horizon = 30;     // rows per chunk. REQUIRES: 1..30. Default: 30
  int max_robots = 16;  // sessions kept at once (least recent evicted). Default: 16
  // Stop after answering this many observations (0: until `stop`). For tests.
  int64_t max_answers = 0;
  // Announced once on rt/wla3/policy_status (policy_kind "scripted-expert"), so that a
  // robot can be told to trust this service (RobotOptions::trust_service).
  // Default: "expert-serve-<host>-<pid>".
  std::string service_id;
  // The ROS 2 namespace whose robot topics it serves (robot_topics.h; "": the shared
  // ones). REQUIRES: a valid namespace. Default: ""
  std::string ns;
  Status Validate() const;
};

struct ExpertServeCounters {
  int64_t observations = 0;
  int64_t answered = 0;
  int64_t bad_scene = 0;  // observations whose scene_id could not be used
  int64_t plans = 0;      // episodes planned
  int64_t results = 0;    // episode results seen
};

// Serves the scripted expert until `stop` is set (polled every 50 ms). Prints one line
// per episode result it sees on rt/wla3/episode_results to stdout.
Expected<ExpertServeCounters> ServeExpert(dds::Participant& participant,
                                          const ExpertServeOptions& options,
                                          const std::atomic<bool>& stop);

}  // namespace wla3::g1sim
