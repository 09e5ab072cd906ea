#include "wla3/common/child_process.h"

#include <gtest/gtest.h>
#include <signal.h>

#include "wla3/testing/support.h"

namespace wla3 {
namespace {

TEST(Child, ReportsTheExitStatusAndTheOutput) {
  testing::TempDir dir("child");
  auto c = Child::Spawn("/bin/sh", {"-c", "echo to-out; echo to-err >&2; exit 3"},
                        dir.File("log"));
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(WaitFor(**c, Deadline::InMillis(10000)), 3);
  EXPECT_NE((*c)->Output().find("to-out"), std::string::npos);
  EXPECT_NE((*c)->Output().find("to-err"), std::string::npos);
  // A program that does not exist shows as exit status 127.
  auto missing = Child::Spawn(dir.File("no-such-program"), {}, dir.File("log2"));
  ASSERT_TRUE(missing.ok());
  EXPECT_EQ(WaitFor(**missing, Deadline::InMillis(10000)), 127);
}

TEST(Child, AWaitEndsAtItsDeadlineAndTheDestructorKillsTheChild) {
  testing::TempDir dir("child");
  pid_t pid = -1;
  {
    auto c = Child::Spawn("/bin/sh", {"-c", "echo $$; exec sleep 60"}, dir.File("log"));
    ASSERT_TRUE(c.ok());
    EXPECT_EQ(WaitFor(**c, Deadline::InMillis(300)), std::nullopt);
    pid = std::stoi((*c)->Output());
    EXPECT_EQ(::kill(pid, 0), 0) << "still running after the wait gave up";
  }
  EXPECT_NE(::kill(pid, 0), 0) << "the destructor left the child running";
}

TEST(FindOnPath, FindsAnExecutableAndSaysWhenThereIsNone) {
  EXPECT_FALSE(FindOnPath("sh").empty());
  EXPECT_EQ(FindOnPath("wla3-no-such-program"), "");
}

}  // namespace
}  // namespace wla3
