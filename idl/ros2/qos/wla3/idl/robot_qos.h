// The QoS of each robot-facing topic (robot_topics.h), written once for every writer and
// reader of it: the robot client and the scripted expert (clients/g1sim), the policy
// service (services), `wla3 topic` (clients/cli). docs/topics.md "Robot topics".
//
// Every topic has a bound on one sample's serialized size (TopicQos::max_sample_bytes):
// a reader refuses a larger sample from any participant before it is reassembled, so a
// robot or a policy on a shared network cannot make a peer hold more than depth x bound
// bytes per topic, and a writer refuses to send one, naming the bound.
#pragma once

#include <cstdint>

#include "wla3/dds/topic_qos.h"

namespace wla3::idl {

// Observations: three cameras of up to 2048 x 2048 pixels of up to 4 bytes (the largest
// frames wla3-policy accepts, policy.h kMaxCameraSize, asserts it fits) and the state.
inline constexpr int64_t kObservationMaxBytes = int64_t{64} << 20;
// A chunk: 30 x 32 actions and their mask, with its header (about 9 KiB).
inline constexpr int64_t kActionChunkMaxBytes = int64_t{256} << 10;
// A service's status lists every robot it serves (a few hundred bytes each, up to
// wla3-policy --max-robots), beside its normalisation statistics.
inline constexpr int64_t kPolicyStatusMaxBytes = int64_t{4} << 20;
inline constexpr int64_t kEpisodeResultMaxBytes = int64_t{64} << 10;
inline constexpr int64_t kChunkTimingMaxBytes = int64_t{64} << 10;

// Readers serving several robots keep the last 8 observations and chunks (docs/topics.md);
// one chunk for one robot must not replace another robot's before it is taken.
inline constexpr int kRobotHistory = 8;

// Observations are best effort (a newer one replaces a lost one); a robot writes with
// depth 1, a policy reads with kRobotHistory.
inline dds::TopicQos ObservationQos(int depth) {
  return {.reliable = false,
          .transient_local = false,
          .history_depth = depth,
          .max_sample_bytes = kObservationMaxBytes};
}
inline dds::TopicQos ChunkQos() {
  return {.reliable = true,
          .transient_local = false,
          .history_depth = kRobotHistory,
          .max_sample_bytes = kActionChunkMaxBytes};
}
// Results are few and matter to whoever tabulates them: a reader that matches while the
// robot still runs gets every result of the run (readers ask for transient-local).
inline dds::TopicQos EpisodeResultQos() {
  return {.reliable = true,
          .transient_local = true,
          .history_depth = 64,
          .max_sample_bytes = kEpisodeResultMaxBytes};
}
// The expert only reacts to results of live episodes; it does not want a robot's history.
inline dds::TopicQos LiveEpisodeResultQos() {
  return {.reliable = true,
          .transient_local = false,
          .history_depth = 16,
          .max_sample_bytes = kEpisodeResultMaxBytes};
}
// A policy service's status: the latest one per writer, kept for late joiners.
inline dds::TopicQos PolicyStatusQos() {
  return {.reliable = true,
          .transient_local = true,
          .history_depth = 1,
          .max_sample_bytes = kPolicyStatusMaxBytes};
}
// Per-chunk timing, best effort: a diagnostic stream.
inline dds::TopicQos ChunkTimingQos() {
  return {.reliable = false,
          .transient_local = false,
          .history_depth = kRobotHistory,
          .max_sample_bytes = kChunkTimingMaxBytes};
}

}  // namespace wla3::idl
