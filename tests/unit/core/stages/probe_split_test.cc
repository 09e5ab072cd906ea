#include "wla3/stages/probe_split.h"

#include <gtest/gtest.h>

namespace wla3::stages {
namespace {

// One rule for every reader: with m = 3 and seeds 0..5, seeds 2 and 5 are test, 1 and 4
// validation, 0 and 3 training; with m = 2 there is no validation seed.
TEST(ProbeSplit, TestIsTheLastResidueValidationTheOneBeforeAndTheRestTrain) {
  const ProbeSplit three[] = {ProbeSplit::kTrain, ProbeSplit::kValidation, ProbeSplit::kTest,
                              ProbeSplit::kTrain, ProbeSplit::kValidation, ProbeSplit::kTest};
  for (int seed = 0; seed < 6; ++seed) EXPECT_EQ(ProbeSplitOf(seed, 3), three[seed]) << seed;
  for (int seed = 0; seed < 6; ++seed)
    EXPECT_EQ(ProbeSplitOf(seed, 2), seed % 2 ? ProbeSplit::kTest : ProbeSplit::kTrain) << seed;
  EXPECT_EQ(ProbeSplitOf(1009, 10), ProbeSplit::kTest);
  EXPECT_EQ(ProbeSplitOf(1008, 10), ProbeSplit::kValidation);
  EXPECT_EQ(ProbeSplitOf(1000, 10), ProbeSplit::kTrain);
}

// Scored on test, every other episode trains (validation included); scored on
// validation, the test episodes are never read.
TEST(ProbeSplit, ScoredOnTestTheValidationEpisodesTrainScoredOnValidationTestIsUnread) {
  EXPECT_EQ(ProbeUseOf(0, 3, ProbeSplit::kTest), ProbeUse::kTrain);
  EXPECT_EQ(ProbeUseOf(1, 3, ProbeSplit::kTest), ProbeUse::kTrain);
  EXPECT_EQ(ProbeUseOf(2, 3, ProbeSplit::kTest), ProbeUse::kScore);
  EXPECT_EQ(ProbeUseOf(0, 3, ProbeSplit::kValidation), ProbeUse::kTrain);
  EXPECT_EQ(ProbeUseOf(1, 3, ProbeSplit::kValidation), ProbeUse::kScore);
  EXPECT_EQ(ProbeUseOf(2, 3, ProbeSplit::kValidation), ProbeUse::kSkip);
}

}  // namespace
}  // namespace wla3::stages
