// The names of the robot-facing topics (docs/topics.md "Robot topics"), written once for
// every program that speaks them: the robot client and the scripted expert
// (clients/g1sim), the policy service (services/policy). Their types are in robot.idl
// and policy.idl beside this folder; the `rt/` prefix is ROS 2's for topics.
#pragma once

namespace wla3::idl {

inline constexpr char kObservationTopic[] = "rt/wla3/observations";       // robot.idl
inline constexpr char kActionChunkTopic[] = "rt/wla3/action_chunks";      // robot.idl
inline constexpr char kEpisodeResultTopic[] = "rt/wla3/episode_results";  // robot.idl
inline constexpr char kPolicyStatusTopic[] = "rt/wla3/policy_status";     // policy.idl
inline constexpr char kChunkTimingTopic[] = "rt/wla3/chunk_timing";       // policy.idl

}  // namespace wla3::idl
