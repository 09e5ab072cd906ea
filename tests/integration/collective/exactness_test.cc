// DESIGN.md §5's core correctness test: the regress stage with 1, 2 and 3 worker
// processes on the same global batches ends with the same parameters (1e-5 relative);
// within a run every rank's parameters and EMA normalisers are bitwise identical.
#include <gtest/gtest.h>

#include "regress_runs.h"

namespace wla3::testing {
namespace {

void ExpectRanksIdentical(const RegressRun& run, int steps) {
  for (size_t m = 0; m < run.logs.size(); ++m) {
    ASSERT_EQ(0, run.exit_codes[m]) << "member " << m << ":\n" << run.logs[m];
    ASSERT_EQ(static_cast<size_t>(steps), run.steps[m].size()) << run.logs[m];
    ASSERT_FALSE(run.params[m].empty());
    EXPECT_EQ(0, std::memcmp(run.params[0].data(), run.params[m].data(),
                             run.params[0].size() * sizeof(float)))
        << "member " << m << " parameters differ from member 0";
    for (int s = 0; s < steps; ++s) {
      // %a prints exact bits: equal strings are equal floats.
      EXPECT_EQ(run.steps[0][s].at("ema0"), run.steps[m][s].at("ema0")) << "step " << s;
      EXPECT_EQ(run.steps[0][s].at("ema1"), run.steps[m][s].at("ema1")) << "step " << s;
      EXPECT_EQ(run.steps[0][s].at("hash"), run.steps[m][s].at("hash")) << "step " << s;
    }
  }
}

void ExpectMatchesSingleWorker(const RegressRun& single, const RegressRun& run, int steps) {
  const double rel = RelativeDifference(single.params[0], run.params[0]);
  std::printf("final parameters, relative L2 difference vs 1 worker: %.3g\n", rel);
  EXPECT_LE(rel, 1e-5) << "final parameters vs 1 worker";
  for (int s = 0; s < steps; ++s) {
    for (const char* k : {"ema0", "ema1"}) {
      const double a = HexFloat(single.steps[0][s].at(k)), b = HexFloat(run.steps[0][s].at(k));
      EXPECT_LE(std::abs(a - b), 1e-5 * std::abs(a)) << k << " at step " << s;
    }
  }
}

TEST(RegressExactness, OneTwoThreeWorkersAgree) {
  const int steps = 50;
  RegressRun one = RunRegress({.name = "exact1", .world = 1, .steps = steps});
  ExpectRanksIdentical(one, steps);
  RegressRun two = RunRegress({.name = "exact2", .world = 2, .steps = steps});
  ExpectRanksIdentical(two, steps);
  RegressRun three = RunRegress({.name = "exact3", .world = 3, .steps = steps});
  ExpectRanksIdentical(three, steps);
  ASSERT_FALSE(HasFailure());
  ExpectMatchesSingleWorker(one, two, steps);
  ExpectMatchesSingleWorker(one, three, steps);
  // It trained: both branch losses of the last 5 steps are well below the first 5.
  for (const char* k : {"loss0", "loss1"}) {
    double first = 0, last = 0;
    for (int s = 0; s < 5; ++s) {
      first += HexFloat(one.steps[0][s].at(k));
      last += HexFloat(one.steps[0][steps - 1 - s].at(k));
    }
    EXPECT_LT(last, 0.5 * first) << k;
  }
  // The worker count changes the summation order, so the runs are not bitwise equal
  // (if they were, the comparison above would prove nothing about the reduction).
  EXPECT_NE(0, std::memcmp(one.params[0].data(), three.params[0].data(),
                           one.params[0].size() * sizeof(float)));
}

TEST(RegressExactness, DdsDataSharingAndUdpTransportsAgreeWithOneWorker) {
  const int steps = 30;
  RegressRun one = RunRegress({.name = "exactdds1", .world = 1, .steps = steps});
  ExpectRanksIdentical(one, steps);
  RegressRun dds = RunRegress({.name = "exactdds3", .world = 3, .mode = "dds", .steps = steps});
  ExpectRanksIdentical(dds, steps);
  RegressRun net = RunRegress({.name = "exactnet2", .world = 2, .mode = "net", .steps = steps});
  ExpectRanksIdentical(net, steps);
  ASSERT_FALSE(HasFailure());
  ExpectMatchesSingleWorker(one, dds, steps);
  ExpectMatchesSingleWorker(one, net, steps);
}

}  // namespace
}  // namespace wla3::testing
