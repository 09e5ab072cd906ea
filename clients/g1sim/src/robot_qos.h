// The QoS and stamps of the robot topics (robot_topics.h), shared by the robot client
// and the expert server. Private to g1sim: it names the IDL types.
#pragma once

#include <chrono>
#include <cstdint>

#include "wla3/dds/endpoint.h"
#include "wla3/idl/robot_time.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace wla3::g1sim {
namespace msg = wla3_msgs::msg;

// Chunk topic: one sample per answer, unkeyed and shared by every robot, so readers and
// the expert's writer keep a few samples: a chunk for one robot must not replace
// another robot's before it is taken (keep-last 1 per robot).
inline constexpr int kChunkHistory = 8;

inline msg::Time WallTime() {
  return idl::TimeFromNanos(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count());
}

inline dds::TopicQos ObservationQos(int depth) {
  return {.reliable = false, .transient_local = false, .history_depth = depth};
}
inline dds::TopicQos ChunkQos(int depth) {
  return {.reliable = true, .transient_local = false, .history_depth = depth};
}
// Results are few and matter to whoever tabulates them: a reader that matches while the
// robot still runs gets every result of the run (readers ask for transient-local).
inline dds::TopicQos ResultQos() {
  return {.reliable = true, .transient_local = true, .history_depth = 64};
}
// A policy service's status (docs/topics.md): the latest one per writer, kept for
// late joiners, as wla3-policy writes it.
inline dds::TopicQos PolicyStatusQos() {
  return {.reliable = true, .transient_local = true, .history_depth = 1};
}
// The expert only reacts to results of live episodes; it does not want a robot's history.
inline dds::TopicQos LiveResultQos() {
  return {.reliable = true, .transient_local = false, .history_depth = 16};
}

}  // namespace wla3::g1sim
