// robot.idl's Time (the builtin_interfaces/Time layout: int32 sec, uint32 nanosec) and the
// int64 nanoseconds since the epoch that the code keeps, converted in one place for every
// user of wla3_idl_robot.
//
// CONTRACT: NanosFromTime(TimeFromNanos(ns)) == ns for every ns whose seconds fit int32
// (1901..2038, the ROS 2 layout's range). Before the epoch, sec floors and nanosec stays
// in [0, 1e9), as builtin_interfaces/Time requires.
#pragma once

#include <cstdint>

#include "wla3_idl/robot.h"

namespace wla3::idl {

inline constexpr int64_t kNanosPerSecond = 1000000000;

inline wla3_msgs::msg::Time TimeFromNanos(int64_t ns) {
  int64_t sec = ns / kNanosPerSecond;
  int64_t rem = ns % kNanosPerSecond;
  if (rem < 0) {  // C++ division truncates toward zero; the layout wants the floor
    rem += kNanosPerSecond;
    --sec;
  }
  wla3_msgs::msg::Time t;
  t.sec(static_cast<int32_t>(sec));
  t.nanosec(static_cast<uint32_t>(rem));
  return t;
}

inline int64_t NanosFromTime(const wla3_msgs::msg::Time& t) {
  return static_cast<int64_t>(t.sec()) * kNanosPerSecond + static_cast<int64_t>(t.nanosec());
}

}  // namespace wla3::idl
