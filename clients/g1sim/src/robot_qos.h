// The robot topics' QoS (wla3/idl/robot_qos.h, shared with the policy service) and
// stamps, for the robot client and the expert server. Private to g1sim: it names the IDL
// types.
#pragma once

#include <chrono>
#include <cstdint>

#include "wla3/dds/endpoint.h"
#include "wla3/idl/robot_qos.h"
#include "wla3/idl/robot_time.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace wla3::g1sim {
namespace msg = wla3_msgs::msg;

using idl::ChunkQos;
using idl::EpisodeResultQos;
using idl::kRobotHistory;
using idl::LiveEpisodeResultQos;
using idl::ObservationQos;
using idl::PolicyStatusQos;

inline msg::Time WallTime() {
  return idl::TimeFromNanos(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                std::chrono::system_clock::now().time_since_epoch())
                                .count());
}

}  // namespace wla3::g1sim
