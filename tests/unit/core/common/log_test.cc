#include "wla3/common/log.h"

#include <gtest/gtest.h>

namespace wla3 {
namespace {

TEST(LogLevel, ParsesKnownNamesAndRejectsOthers) {
  EXPECT_EQ(*ParseLogLevel("debug"), LogLevel::kDebug);
  EXPECT_EQ(*ParseLogLevel("warn"), LogLevel::kWarning);
  auto bad = ParseLogLevel("loud");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("valid: debug, info, warning, error, off"),
            std::string::npos);
}

TEST(Log, LinesBelowTheLevelAreNotEvaluated) {
  SetLogLevel(LogLevel::kWarning);
  int evaluated = 0;
  auto side_effect = [&] { return ++evaluated; };
  WLA3_LOG(kInfo, "test") << side_effect();
  EXPECT_EQ(evaluated, 0);
  testing::internal::CaptureStderr();
  WLA3_LOG(kError, "test") << "visible " << side_effect();
  std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(evaluated, 1);
  EXPECT_NE(err.find(" E test] visible 1"), std::string::npos) << err;
  SetLogLevel(LogLevel::kInfo);
}

}  // namespace
}  // namespace wla3
