#include "wla3/g1sim/expert_server.h"

#include <gtest/gtest.h>

namespace wla3::g1sim {
namespace {

TEST(ExpertServeOptions, ValidateNamesTheBadOption) {
  ExpertServeOptions s;
  EXPECT_TRUE(s.Validate().ok());
  s.horizon = 31;
  EXPECT_NE(s.Validate().message().find("horizon"), std::string::npos);
  s = {};
  s.noise = -1;
  EXPECT_NE(s.Validate().message().find("noise"), std::string::npos);
  s = {};
  s.max_robots = 0;
  EXPECT_NE(s.Validate().message().find("max_robots"), std::string::npos);
}

}  // namespace
}  // namespace wla3::g1sim
