// Faults of the data-parallel training loop across real processes (presence over DDS):
// kill -9 of a worker under each collective transport, a worker joining mid-run, too few
// workers left, and NaN in one rank's gradients.
#include <gtest/gtest.h>

#include <csignal>
#include <thread>

#include "fault_cluster.h"

namespace wla3::testing {
namespace {

// kill -9 of one member of three, under each collective transport: the shared-memory
// segments ("shm"), DDS data-sharing ("dds") and DDS over UDP ("net"). A transport's
// readers and writers die with the process in the middle of a reduction; the survivors
// never crash, re-form on two within the lease and finish the uninterrupted run's result.
class KillNineUnder : public ::testing::TestWithParam<std::string> {};

TEST_P(KillNineUnder, OneWorkerOfThreeAndTrainingContinuesOnTwo) {
  const std::string mode = GetParam();
  const int steps = 60;
  RegressRun reference = RunRegress({.name = "killref" + mode, .world = 1, .steps = steps});
  ASSERT_EQ(0, reference.exit_codes[0]) << reference.logs[0];

  Cluster c({.name = "kill9" + mode,
             .world = 3,
             .mode = mode,
             .steps = steps,
             .flags = SlowSteps({"--min-world", "2", "--max-world", "3"})});
  for (int m = 0; m < 3; ++m) c.Start(m);
  ASSERT_TRUE(WaitForStep(c.Log(2), 15, std::chrono::seconds(30))) << ReadAll(c.Log(2));
  const int64_t killed_ms = NowMs();
  c.procs.Kill9(c.pids[2]);
  for (int m = 0; m < 2; ++m) {
    const int rc = c.Wait(m, 60);
    const std::string log = ReadAll(c.Log(m));
    ASSERT_EQ(0, rc) << log;
    auto lines = Lines(log, "step=");
    ASSERT_FALSE(lines.empty());
    EXPECT_EQ("2", lines.back().at("world")) << log;
    EXPECT_EQ(std::to_string(steps - 1), lines.back().at("step"));
    // The first step completed by the world of two: within the lease plus a step (plus
    // slack for forming the generation on a busy machine).
    const int64_t resumed_ms = FirstStepOnWorld(lines, "2");
    ASSERT_GT(resumed_ms, 0) << log;
    std::printf("member %d: first step on two workers %lld ms after kill -9 (lease %d ms)\n", m,
                static_cast<long long>(resumed_ms - killed_ms), kLeaseMs);
    EXPECT_LT(resumed_ms - killed_ms, kLeaseMs + 1500) << log;
  }
  const auto p0 = ReadFloats(c.dir + "/m0.params"), p1 = ReadFloats(c.dir + "/m1.params");
  ASSERT_EQ(p0.size(), p1.size());
  EXPECT_EQ(0, std::memcmp(p0.data(), p1.data(), p0.size() * sizeof(float)));
  // Rolled back to the last commit and replayed the same global batches: the result is
  // the uninterrupted single-worker run's, up to round-off.
  EXPECT_LE(RelativeDifference(reference.params[0], p0), 1e-5);
}

INSTANTIATE_TEST_SUITE_P(CollectiveFaults, KillNineUnder, ::testing::Values("shm", "dds", "net"),
                         [](const auto& info) { return info.param; });

// A straggler: one member of three is stopped (SIGSTOP) for three leases, then continued.
// The two others re-form without it within a lease. The stopped member, fenced, finds
// its gradients refused by generation, asks to join as a new member would, is invited,
// takes the running state and ends with the same parameters as the others; all of them
// equal the uninterrupted single-worker run's.
TEST(CollectiveFaults, AStoppedWorkerIsFencedAndNeverAddsIntoAnotherGeneration) {
  const int steps = 300;
  RegressRun reference = RunRegress({.name = "stopref", .world = 1, .steps = steps});
  ASSERT_EQ(0, reference.exit_codes[0]) << reference.logs[0];
  // 50 ms a step: the others are near step 55 when the stopped member wakes and run
  // another 12 s while it asks to join and is invited. At 25 ms they had 5 s left, and
  // on a loaded machine (ctest -j 2) could finish first; it then failed alone, correctly
  // but not what this test is about.
  Cluster c({.name = "straggler",
             .world = 3,
             .steps = steps,
             .flags = SlowSteps({"--min-world", "2", "--max-world", "3"}, 50)});
  for (int m = 0; m < 3; ++m) c.Start(m);
  ASSERT_TRUE(WaitForStep(c.Log(2), 15, std::chrono::seconds(30))) << ReadAll(c.Log(2));
  ASSERT_EQ(0, ::kill(c.pids[2], SIGSTOP));
  const int64_t stopped_ms = NowMs();
  std::this_thread::sleep_for(std::chrono::milliseconds(3 * kLeaseMs));
  ASSERT_EQ(0, ::kill(c.pids[2], SIGCONT));
  for (int m = 0; m < 2; ++m) {
    const int rc = c.Wait(m, 60);
    const std::string log = ReadAll(c.Log(m));
    ASSERT_EQ(0, rc) << log;
    auto lines = Lines(log, "step=");
    ASSERT_FALSE(lines.empty());
    EXPECT_EQ(std::to_string(steps - 1), lines.back().at("step"));
    const int64_t on_two_ms = FirstStepOnWorld(lines, "2");
    ASSERT_GT(on_two_ms, 0) << "member " << m << " never stepped without the stopped one\n" << log;
    std::printf("member %d: first step on two workers %lld ms after SIGSTOP (lease %d ms)\n", m,
                static_cast<long long>(on_two_ms - stopped_ms), kLeaseMs);
    EXPECT_LT(on_two_ms - stopped_ms, kLeaseMs + 1500) << log;
  }
  const int rc2 = c.Wait(2, 60);
  const std::string log2 = ReadAll(c.Log(2));
  ASSERT_EQ(0, rc2) << log2;
  EXPECT_NE(log2.find("peer is in a newer generation"), std::string::npos) << log2;
  auto back = Lines(log2, "step=");
  ASSERT_FALSE(back.empty());
  EXPECT_EQ("3", back.back().at("world")) << log2;  // rejoined
  EXPECT_EQ(std::to_string(steps - 1), back.back().at("step"));
  const auto p0 = ReadFloats(c.dir + "/m0.params"), p1 = ReadFloats(c.dir + "/m1.params"),
             p2 = ReadFloats(c.dir + "/m2.params");
  ASSERT_EQ(p0.size(), p1.size());
  ASSERT_EQ(p0.size(), p2.size());
  EXPECT_EQ(0, std::memcmp(p0.data(), p1.data(), p0.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(p0.data(), p2.data(), p0.size() * sizeof(float)));
  // Round-off of 300 steps summed over 1, 2 and 3 workers.
  EXPECT_LE(RelativeDifference(reference.params[0], p0), 3e-5);
}

TEST(CollectiveFaults, WorkerJoiningMidRunReceivesTheStateAndTakesPart) {
  // Long enough (~4 s) for a new process to be discovered (~1 s) and admitted.
  const int steps = 150;
  RegressRun reference = RunRegress({.name = "joinref", .world = 1, .steps = steps});
  ASSERT_EQ(0, reference.exit_codes[0]) << reference.logs[0];
  Cluster c({.name = "join",
             .world = 2,
             .steps = steps,
             .flags = SlowSteps({"--min-world", "2", "--max-world", "3"})});
  c.Start(0);
  c.Start(1);
  ASSERT_TRUE(WaitForStep(c.Log(0), 10, std::chrono::seconds(30))) << ReadAll(c.Log(0));
  c.Start(5);  // member id 5: a new process
  for (int m : {0, 1, 5}) {
    const int rc = c.Wait(m, 60);
    ASSERT_EQ(0, rc) << "member " << m << ":\n" << ReadAll(c.Log(m));
  }
  auto joiner = Lines(ReadAll(c.Log(5)), "step=");
  ASSERT_FALSE(joiner.empty());
  EXPECT_GT(std::stoi(joiner.front().at("step")), 10);  // it started from the broadcast state
  EXPECT_EQ("3", joiner.front().at("world"));
  EXPECT_EQ(std::to_string(steps - 1), joiner.back().at("step"));
  const auto p0 = ReadFloats(c.dir + "/m0.params"), p5 = ReadFloats(c.dir + "/m5.params");
  ASSERT_EQ(p0.size(), p5.size());
  EXPECT_EQ(0, std::memcmp(p0.data(), p5.data(), p0.size() * sizeof(float)));
  EXPECT_LE(RelativeDifference(reference.params[0], p0), 1e-5);
}

TEST(CollectiveFaults, BelowMinWorldTheAttemptFailsWithAClearReason) {
  Cluster c({.name = "minworld",
             .world = 3,
             .steps = 400,
             .flags = SlowSteps({"--min-world", "3", "--max-world", "3"})});
  for (int m = 0; m < 3; ++m) c.Start(m);
  ASSERT_TRUE(WaitForStep(c.Log(0), 5, std::chrono::seconds(30))) << ReadAll(c.Log(0));
  const int64_t killed_ms = NowMs();
  c.procs.Kill9(c.pids[1]);
  for (int m : {0, 2}) {
    const int rc = c.Wait(m, 30);  // bounded: no hang
    const std::string log = ReadAll(c.Log(m));
    EXPECT_EQ(3, rc) << log;
    EXPECT_NE(std::string::npos, log.find("min world size")) << log;
    EXPECT_NE(std::string::npos, log.find("members [1] lost")) << log;
  }
  std::printf("survivors gave up %lld ms after kill -9\n",
              static_cast<long long>(NowMs() - killed_ms));
  EXPECT_LT(NowMs() - killed_ms, 15000);
}

TEST(CollectiveFaults, NanInOneRanksGradientIsSkippedIdenticallyEverywhere) {
  const int steps = 20;
  RegressRun run = RunRegress({.name = "nan",
                               .world = 3,
                               .steps = steps,
                               .flags = {"--inject-nan-step", "7", "--inject-nan-member", "1"}});
  for (int m = 0; m < 3; ++m) {
    ASSERT_EQ(0, run.exit_codes[m]) << run.logs[m];
    ASSERT_EQ(static_cast<size_t>(steps), run.steps[m].size());
    for (int s = 0; s < steps; ++s) {
      EXPECT_EQ(s == 7 ? "1" : "0", run.steps[m][s].at("skipped"))
          << "member " << m << " step " << s;
      EXPECT_EQ(run.steps[0][s].at("ema0"), run.steps[m][s].at("ema0"));
    }
    // The EMA did not move on the skipped step.
    EXPECT_EQ(run.steps[m][6].at("ema0"), run.steps[m][7].at("ema0"));
    EXPECT_NE(std::string::npos, run.logs[m].find("done steps=20 skipped=1")) << run.logs[m];
    EXPECT_EQ(0, std::memcmp(run.params[0].data(), run.params[m].data(),
                             run.params[0].size() * sizeof(float)));
  }
}

}  // namespace
}  // namespace wla3::testing
