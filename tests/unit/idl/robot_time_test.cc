#include "wla3/idl/robot_time.h"

#include <gtest/gtest.h>

namespace wla3::idl {
namespace {

TEST(RobotTime, SplitsIntoSecondsAndNanosecondsAndRoundTrips) {
  const wla3_msgs::msg::Time t = TimeFromNanos(1766620800123456789);
  EXPECT_EQ(t.sec(), 1766620800);
  EXPECT_EQ(t.nanosec(), 123456789u);
  EXPECT_EQ(NanosFromTime(t), 1766620800123456789);
  EXPECT_EQ(TimeFromNanos(0).sec(), 0);
  EXPECT_EQ(TimeFromNanos(0).nanosec(), 0u);
  EXPECT_EQ(TimeFromNanos(kNanosPerSecond - 1).sec(), 0);
  EXPECT_EQ(TimeFromNanos(kNanosPerSecond - 1).nanosec(), 999999999u);
}

TEST(RobotTime, BeforeTheEpochTheSecondsFloorAndTheNanosecondsStayInRange) {
  const wla3_msgs::msg::Time t = TimeFromNanos(-1);
  EXPECT_EQ(t.sec(), -1);
  EXPECT_EQ(t.nanosec(), 999999999u);
  EXPECT_EQ(NanosFromTime(t), -1);
  EXPECT_EQ(TimeFromNanos(-kNanosPerSecond).sec(), -1);
  EXPECT_EQ(TimeFromNanos(-kNanosPerSecond).nanosec(), 0u);
  EXPECT_EQ(NanosFromTime(TimeFromNanos(-2500000000)), -2500000000);
}

}  // namespace
}  // namespace wla3::idl
