// Wall-clock faults across real processes, with libfaketime (Debian's faketime) preloaded
// into chosen processes: hosts whose clocks disagree by 5 s either way, and a
// coordinator whose wall clock steps 60 s forward or back while it waits to adopt a
// running attempt. Monotonic time is left alone (FAKETIME_DONT_FAKE_MONOTONIC), as an NTP
// step leaves it. Skipped, with the reason, where libfaketime is not installed.
#include <gtest/gtest.h>

#include <signal.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "cluster_queries.h"
#include "wla3/testing/history_checker.h"
#include "wla3/testing/process_cluster.h"

namespace wla3 {
namespace {

using nlohmann::json;
using testing::JobStatus;
using testing::ProcessCluster;
using testing::WaitForStep;

constexpr const char* kFaketime = "/usr/lib/x86_64-linux-gnu/faketime/libfaketimeMT.so.1";

// The environment that runs a process `offset` ("+5s", "-5s") off the true wall clock.
std::map<std::string, std::string> Skewed(const std::string& offset) {
  return {{"LD_PRELOAD", kFaketime},
          {"FAKETIME", offset},
          {"FAKETIME_DONT_FAKE_MONOTONIC", "1"}};
}

// The environment that runs a process on the offset written in `file`, re-read every
// second: rewriting the file steps that process's wall clock.
std::map<std::string, std::string> Steppable(const std::string& file) {
  return {{"LD_PRELOAD", kFaketime},
          {"FAKETIME_TIMESTAMP_FILE", file},
          {"FAKETIME_CACHE_DURATION", "1"},
          {"FAKETIME_DONT_FAKE_MONOTONIC", "1"}};
}

std::string Submit(ProcessCluster& c, const std::string& yaml) {
  const std::string path = c.dir() + "/job-" + std::to_string(std::rand()) + ".yaml";
  std::ofstream(path) << yaml;
  auto r = c.Cli({"submit", path});
  EXPECT_EQ(r.exit_code, 0) << r.output;
  return r.output.substr(0, r.output.find_first_of(" \n"));
}

std::string Regress(int world, int steps) {
  return "version: 1\nname: clock\nseed: 3\npipeline:\n  - stage: regress\n    world_size: " +
         std::to_string(world) + "\n    max_attempts: 3\n    options: {steps: " +
         std::to_string(steps) + ", hidden: 8, global_batch: 8, hash_every: 50}\n";
}

class ClockFault : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!std::filesystem::exists(kFaketime))
      GTEST_SKIP() << kFaketime << " is missing (Debian package faketime)";
  }
};

// Two workers, one S s ahead of the coordinator and one S s behind, train a two-rank job
// and run a one-rank one on each: no worker is ever declared lost, no attempt is run
// twice, and the history holds. S is 5 (the skew hosts may have) and 60. Offsets are
// never negative: under a negative FAKETIME, libfaketime 0.9.10 also lengthens the
// process's timed waits and its DDS liveliness stalls, which no real skew does. So the
// coordinator runs S s ahead of the true clock, one worker 2S s ahead and the other on
// the true clock.
class ClockSkew : public ClockFault, public ::testing::WithParamInterface<int> {};

TEST_P(ClockSkew, WorkersAheadAndBehindTheCoordinatorTrainAndAreNeverLost) {
  const int skew_s = GetParam();
  ProcessCluster::Options o = ProcessCluster::WithWorkers(0);
  o.coordinator_env = Skewed("+" + std::to_string(skew_s) + "s");
  ProcessCluster c(o);
  ASSERT_TRUE(c.StartCoordinator().ok()) << c.Logs();
  // The worker ahead starts last, and the jobs come within seconds of its start: by its
  // clock, it started after the coordinator placed them.
  ASSERT_TRUE(c.StartWorker("behind").ok()) << c.Logs();
  ASSERT_TRUE(c.StartWorker("ahead", {}, Skewed("+" + std::to_string(2 * skew_s) + "s")).ok())
      << c.Logs();
  ASSERT_TRUE(c.WaitForWorkers(2, "idle", Deadline::InMillis(20000))) << c.Logs();
  const std::string both = Submit(c, Regress(2, 20000));
  const std::string one = Submit(c, Regress(1, 20000));
  const std::string other = Submit(c, Regress(1, 20000));
  for (const std::string& id : {both, one, other}) {
    auto w = c.Cli({"watch", "--no-tty", id}, 120000);
    ASSERT_EQ(w.exit_code, 0) << w.output << c.Logs();
    json st = JobStatus(c, id);
    EXPECT_EQ(st["state"], "succeeded") << st.dump(2);
    EXPECT_EQ(st["attempts"].size(), 1u) << st.dump(2) << c.Logs();
  }
  auto logs = c.Cli({"logs", both});
  EXPECT_EQ(logs.output.find("lost"), std::string::npos) << logs.output;
  auto history = testing::ReadHistory(c.dir() + "/jobs.db");
  ASSERT_TRUE(history.ok()) << history.status().ToString();
  for (const auto& broken :
       testing::CheckHistory(*history, {.accepted_jobs = {both, one, other}}))
    ADD_FAILURE() << broken;
}

INSTANTIATE_TEST_SUITE_P(Seconds, ClockSkew, ::testing::Values(5, 60),
                         [](const auto& info) { return "skew" + std::to_string(info.param) + "s"; });

// A restarted coordinator waits --adopt-grace-ms for the workers of a running attempt.
// Its wall clock stepping 60 s forward during that wait must not declare the attempt
// lost early (the workers, stopped meanwhile, then claim it and it finishes as its one
// attempt), and stepping 60 s back must not stretch the wait (an attempt whose workers
// are gone is declared lost within the grace, not 60 s later).
TEST_F(ClockFault, ACoordinatorsWallClockStepDoesNotMoveItsAdoptionDeadline) {
  testing::TempDir dir("wla3-clock");
  const std::string offset = dir.File("offset");
  std::ofstream(offset) << "+0s\n";
  ProcessCluster::Options o = ProcessCluster::WithWorkers(2);
  o.coordinator_args = {"--adopt-grace-ms", "15000"};
  o.coordinator_env = Steppable(offset);
  ProcessCluster c(o);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();

  // Forward: the workers are stopped across the restart and the step.
  const std::string job = Submit(c, Regress(2, 3000000));
  ASSERT_TRUE(WaitForStep(c, job, 100, Deadline::InMillis(30000))) << c.Logs();
  c.worker("w1")->Signal(SIGSTOP);
  c.worker("w2")->Signal(SIGSTOP);
  c.KillCoordinator();
  ASSERT_TRUE(c.StartCoordinator().ok()) << c.Logs();
  std::ofstream(offset) << "+60s\n";
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));  // the step is read, ticks run
  c.worker("w1")->Signal(SIGCONT);
  c.worker("w2")->Signal(SIGCONT);
  ASSERT_TRUE(WaitForStep(c, job, 200, Deadline::InMillis(30000))) << c.Logs();
  json st = JobStatus(c, job);
  ASSERT_EQ(st["attempts"].size(), 1u) << "the forward step expired the adoption\n"
                                       << st.dump(2) << c.Logs();
  EXPECT_EQ(c.Cli({"cancel", job}).exit_code, 0);
  c.Cli({"watch", "--no-tty", job}, 60000);

  // Back (from +120 s to +60 s, no negative offset: see the test above): the workers are
  // killed, so nobody will claim the attempt.
  const std::string second = Submit(c, Regress(2, 3000000));
  ASSERT_TRUE(WaitForStep(c, second, 100, Deadline::InMillis(30000))) << c.Logs();
  c.worker("w1")->Kill9();
  c.worker("w2")->Kill9();
  c.KillCoordinator();
  std::ofstream(offset) << "+120s\n";
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));  // past the 1 s cache
  ASSERT_TRUE(c.StartCoordinator().ok()) << c.Logs();
  const int64_t restarted = MonotonicMillis();
  std::ofstream(offset) << "+60s\n";
  const Deadline bound = Deadline::InMillis(15000 + 10000);
  bool lost = false;
  while (!bound.Expired() && !lost) {
    json s = JobStatus(c, second);
    for (const auto& a : s.value("attempts", json::array()))
      if (a.value("state", "") == "lost") lost = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  EXPECT_TRUE(lost) << "the attempt was not declared lost within the grace + 10 s after a "
                       "60 s backward step\n"
                    << JobStatus(c, second).dump(2);
  std::printf("declared lost %lld ms after the restart (grace 15000 ms)\n",
              (long long)(MonotonicMillis() - restarted));
}

}  // namespace
}  // namespace wla3
