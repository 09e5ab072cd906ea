#include "wla3/common/status.h"
#include "wla3/common/check.h"

#include <gtest/gtest.h>

namespace wla3 {
namespace {

Expected<int> ParsePositive(int v) {
  if (v <= 0) return Status::InvalidArgument("value " + std::to_string(v) + " must be > 0");
  return v;
}

Status Doubled(int v, int* out) {
  WLA3_ASSIGN_OR_RETURN(int x, ParsePositive(v));
  *out = 2 * x;
  return Status::Ok();
}

TEST(Status, OkByDefaultAndNamesItsCode) {
  EXPECT_TRUE(Status().ok());
  Status s = Status::NotFound("job j-1");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), Code::kNotFound);
  EXPECT_EQ(s.ToString(), "not_found: job j-1");
  EXPECT_EQ(s.WithContext("status").ToString(), "not_found: status: job j-1");
}

TEST(Expected, CarriesValueOrError) {
  int out = 0;
  EXPECT_TRUE(Doubled(4, &out).ok());
  EXPECT_EQ(out, 8);
  Status bad = Doubled(-1, &out);
  EXPECT_EQ(bad.code(), Code::kInvalidArgument);
  EXPECT_EQ(bad.message(), "value -1 must be > 0");
  EXPECT_EQ(out, 8);
}

TEST(Check, AbortsWithFileAndLine) {
  EXPECT_DEATH({ WLA3_CHECK(1 + 1 == 3) << "arithmetic"; },
               "status_test.cc:[0-9]+\\] CHECK failed: 1 \\+ 1 == 3: arithmetic");
}

}  // namespace
}  // namespace wla3
