#include "wla3/g1sim/robot_client.h"

#include <gtest/gtest.h>

namespace wla3::g1sim {
namespace {

TEST(RobotReport, SuccessTablePerTaskAndSetting) {
  RobotReport r;
  auto add = [&](Task t, uint64_t seed, bool ok) {
    RobotEpisode e;
    e.task = t, e.seed = seed, e.success = ok;
    r.episodes.push_back(e);
  };
  add(Task::kEraser, 0, true);
  add(Task::kEraser, 1, false);
  add(Task::kBook, 5, true);
  const std::string table = r.SuccessTable();
  EXPECT_NE(table.find("| eraser | standard | 0–1 | 2 | 1 | 50.0% |"), std::string::npos) << table;
  EXPECT_NE(table.find("| book | standard | 5–5 | 1 | 1 | 100.0% |"), std::string::npos) << table;
  EXPECT_DOUBLE_EQ(r.MinTaskRate(), 0.5);
}

TEST(RobotOptions, ValidateNamesTheBadOption) {
  RobotOptions o;
  EXPECT_TRUE(o.Validate().ok());
  o.refill = 1.5;
  EXPECT_NE(o.Validate().message().find("refill"), std::string::npos);
  o = {};
  o.blend = "median";
  EXPECT_NE(o.Validate().message().find("latest, average"), std::string::npos);
  o = {};
  o.chunk_deadline_ms = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.episode_timeout_s = 0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.lockstep = true;  // the default pace is 30 Hz
  EXPECT_NE(o.Validate().message().find("lockstep needs rate_hz 0"), std::string::npos);
  o.rate_hz = 0;
  EXPECT_TRUE(o.Validate().ok());
  o.lockstep_latency = 30;  // past the end of any chunk
  EXPECT_NE(o.Validate().message().find("lockstep_latency"), std::string::npos);
}

TEST(RobotCounters, PrintsEveryRejectReason) {
  RobotCounters c;
  c.rejected[static_cast<int>(ChunkReject::kNonFinite)] = 3;
  c.rejected[static_cast<int>(ChunkReject::kLate)] = 2;
  EXPECT_EQ(c.rejected_total(), 5);
  const std::string s = c.ToString();
  EXPECT_NE(s.find("rejected=5 "), std::string::npos) << s;
  EXPECT_NE(s.find("rejected_non_finite=3"), std::string::npos) << s;
  EXPECT_NE(s.find("rejected_late=2"), std::string::npos) << s;
  EXPECT_NE(s.find("rejected_malformed=0"), std::string::npos) << s;
}

}  // namespace
}  // namespace wla3::g1sim
