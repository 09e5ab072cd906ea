#include "wla3/g1sim/action_queue.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace wla3::g1sim {
namespace {

using Actions = std::array<std::array<float, kChunkDimMax>, kChunkHorizonMax>;
using Mask = std::array<std::array<bool, kChunkDimMax>, kChunkHorizonMax>;

struct RawChunk {
  Actions actions{};
  Mask valid{};
  ChunkView view;
  // A well-formed chunk of `horizon` rows for a robot with `dim` coordinates whose
  // action at row i, coordinate j is base + i + 0.01 j.
  RawChunk(int horizon, int dim, float base = 0.f, uint64_t obs_seq = 1, uint32_t obs_step = 0) {
    for (int i = 0; i < horizon; ++i)
      for (int j = 0; j < dim; ++j) {
        actions[i][j] = base + i + 0.01f * j;
        valid[i][j] = true;
      }
    view.horizon = horizon;
    view.action_dim = dim;
    view.obs_seq = obs_seq;
    view.obs_step = obs_step;
    view.actions = &actions;
    view.valid = &valid;
  }
};

ChunkLimits Limits(int dim, double lo = -100, double hi = 100) {
  ChunkLimits l;
  l.dim = dim;
  l.low.assign(dim, lo);
  l.high.assign(dim, hi);
  return l;
}

Chunk Checked(const RawChunk& raw, const ChunkLimits& limits) {
  ChunkCheck c = CheckChunk(raw.view, limits);
  EXPECT_TRUE(c.chunk.has_value()) << c.detail;
  return *c.chunk;
}

TEST(CheckChunk, AcceptsAWellFormedChunk) {
  RawChunk raw(30, 16, 0.f, 7, 12);
  ChunkCheck c = CheckChunk(raw.view, Limits(16));
  ASSERT_TRUE(c.chunk.has_value()) << c.detail;
  EXPECT_EQ(c.chunk->horizon, 30);
  EXPECT_EQ(c.chunk->first_step, 12);
  EXPECT_EQ(c.chunk->obs_seq, 7u);
  EXPECT_NEAR(c.chunk->Row(3)[2], 3.02, 1e-6);
}

TEST(CheckChunk, RejectsWrongShapesAsMalformed) {
  const ChunkLimits limits = Limits(16);
  for (int horizon : {0, -1, 31, 65535}) {
    RawChunk raw(30, 16);
    raw.view.horizon = horizon;
    ChunkCheck c = CheckChunk(raw.view, limits);
    EXPECT_FALSE(c.chunk.has_value()) << horizon;
    EXPECT_EQ(c.reason, ChunkReject::kMalformed) << horizon;
    EXPECT_NE(c.detail.find("horizon"), std::string::npos);
  }
  for (int dim : {0, 7, 15, 17, 32, 33, 65535}) {
    RawChunk raw(30, 16);
    raw.view.action_dim = dim;
    ChunkCheck c = CheckChunk(raw.view, limits);
    EXPECT_EQ(c.reason, ChunkReject::kMalformed) << dim;
    EXPECT_FALSE(c.chunk.has_value());
  }
  RawChunk version(30, 16);
  version.view.version = 2;
  EXPECT_EQ(CheckChunk(version.view, limits).reason, ChunkReject::kMalformed);
  RawChunk none(30, 16);
  none.view.actions = nullptr;
  EXPECT_FALSE(CheckChunk(none.view, limits).chunk.has_value());
}

TEST(CheckChunk, MaskMustMarkExactlyTheRobotsCoordinates) {
  const ChunkLimits limits = Limits(16);
  RawChunk missing(30, 16);
  missing.valid[4][15] = false;
  EXPECT_EQ(CheckChunk(missing.view, limits).reason, ChunkReject::kMalformed);
  RawChunk extra(30, 16);
  extra.valid[0][20] = true;  // another embodiment's coordinate
  ChunkCheck c = CheckChunk(extra.view, limits);
  EXPECT_EQ(c.reason, ChunkReject::kMalformed);
  EXPECT_NE(c.detail.find("coordinate 20"), std::string::npos);
  // Rows past the horizon are not read at all.
  RawChunk short_chunk(10, 16);
  short_chunk.actions[20][0] = std::numeric_limits<float>::quiet_NaN();
  short_chunk.valid[25][3] = true;
  EXPECT_TRUE(CheckChunk(short_chunk.view, limits).chunk.has_value());
}

TEST(CheckChunk, RejectsNonFiniteAndOutOfLimitActions) {
  const ChunkLimits limits = Limits(16, -1, 40);
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    RawChunk raw(30, 16);
    raw.actions[29][15] = bad;
    ChunkCheck c = CheckChunk(raw.view, limits);
    EXPECT_FALSE(c.chunk.has_value());
    EXPECT_EQ(c.reason, ChunkReject::kNonFinite);
  }
  RawChunk high(30, 16);
  high.actions[2][1] = 40.5f;
  EXPECT_EQ(CheckChunk(high.view, limits).reason, ChunkReject::kOutOfLimits);
  RawChunk low(30, 16);
  low.actions[0][0] = -1.01f;
  EXPECT_EQ(CheckChunk(low.view, limits).reason, ChunkReject::kOutOfLimits);
  RawChunk edge(30, 16);
  edge.actions[0][0] = -1.0005f;  // within the tolerance
  EXPECT_TRUE(CheckChunk(edge.view, limits).chunk.has_value());
  // Padding coordinates beyond the robot's are never checked.
  RawChunk pad(30, 16);
  pad.actions[0][30] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_TRUE(CheckChunk(pad.view, limits).chunk.has_value());
}

// A chunk that holds `value` on every coordinate, with the jump bounds of a robot whose
// first `joints` coordinates are joints.
ChunkLimits JointLimits(int dim, int joints) {
  ChunkLimits l = Limits(dim);
  l.joint_dims = joints;
  l.max_step_jump = 0.5;
  l.max_jump = 1.0;
  return l;
}

TEST(CheckChunk, RejectsAJointThatJumpsBetweenRowsAndOnlyOnJoints) {
  const ChunkLimits limits = JointLimits(16, 14);
  RawChunk smooth(30, 16);
  for (auto& row : smooth.actions)
    for (int j = 0; j < 16; ++j) row[j] = 0.1f;
  EXPECT_TRUE(CheckChunk(smooth.view, limits).chunk.has_value());
  RawChunk jump = smooth;
  jump.view.actions = &jump.actions;
  jump.view.valid = &jump.valid;
  for (int i = 10; i < 30; ++i) jump.actions[i][3] = 0.7f;  // +0.6 rad between rows 9 and 10
  ChunkCheck c = CheckChunk(jump.view, limits);
  EXPECT_FALSE(c.chunk.has_value());
  EXPECT_EQ(c.reason, ChunkReject::kJump);
  EXPECT_NE(c.detail.find("joint 3"), std::string::npos) << c.detail;
  EXPECT_NE(c.detail.find("steps 9 and 10"), std::string::npos) << c.detail;
  // A gripper (coordinate 14) may snap shut: the bounds are for joints.
  RawChunk grip = smooth;
  grip.view.actions = &grip.actions;
  grip.view.valid = &grip.valid;
  for (int i = 10; i < 30; ++i) grip.actions[i][14] = 0.9f;
  EXPECT_TRUE(CheckChunk(grip.view, limits).chunk.has_value());
  EXPECT_EQ(ChunkRejectName(ChunkReject::kJump), "jump");
}

TEST(CheckJumpFrom, ComparesTheRowExecutedNextWithTheState) {
  const ChunkLimits limits = JointLimits(2, 2);
  RawChunk raw(30, 2, 0.f, 1, /*obs_step=*/10);
  for (int i = 0; i < 30; ++i) raw.actions[i][0] = raw.actions[i][1] = 0.01f * i;
  const Chunk c = Checked(raw, limits);
  const double near[2] = {0.1, 0.1};
  EXPECT_FALSE(CheckJumpFrom(c, 12, near, limits).has_value()) << "row 2 is 0.02 from it";
  const double far[2] = {0.1, 1.5};
  auto why = CheckJumpFrom(c, 12, far, limits);
  ASSERT_TRUE(why.has_value());
  EXPECT_NE(why->find("joint 1"), std::string::npos) << *why;
  // Before the chunk starts, its first row is what comes next; after it, nothing does.
  const double start_far[2] = {1.2, 0};
  EXPECT_TRUE(CheckJumpFrom(c, 5, start_far, limits).has_value());
  EXPECT_FALSE(CheckJumpFrom(c, 40, far, limits).has_value());
  // No joint bounds: nothing to check.
  EXPECT_FALSE(CheckJumpFrom(c, 12, far, Limits(2)).has_value());
}

TEST(CheckChunk, GarbageNeverCrashes) {
  std::mt19937 rng(5);
  const ChunkLimits limits = Limits(16, -3, 3);
  int accepted = 0;
  for (int trial = 0; trial < 2000; ++trial) {
    RawChunk raw(30, 16);
    for (auto& row : raw.actions)
      for (auto& x : row) {
        uint32_t bits = rng();
        std::memcpy(&x, &bits, sizeof x);
      }
    for (auto& row : raw.valid)
      for (auto& b : row) b = rng() % 8 != 0;
    raw.view.horizon = static_cast<int>(rng() % 70) - 5;
    raw.view.action_dim = static_cast<int>(rng() % 40);
    raw.view.version = rng() % 3;
    accepted += CheckChunk(raw.view, limits).chunk.has_value();
  }
  EXPECT_EQ(accepted, 0);
}

TEST(ActionQueue, LatestReplacesOverlappingSteps) {
  ActionQueue q(2, std::make_unique<LatestBlend>());
  const ChunkLimits limits = Limits(2, -1000, 1000);
  EXPECT_EQ(q.Push(Checked(RawChunk(30, 2, 0.f, 1, 0), limits), 0), 30);
  for (int t = 0; t < 20; ++t) ASSERT_NEAR((*q.Pop(t))[0], t, 1e-6);
  EXPECT_EQ(q.Remaining(20), 10);
  // A chunk answering the observation of step 15 arrives at step 20: rows 0..4 are
  // past, rows 5..14 overlap the queue, rows 15..29 extend it.
  EXPECT_EQ(q.Push(Checked(RawChunk(30, 2, 100.f, 2, 15), limits), 20), 25);
  EXPECT_EQ(q.Remaining(20), 25);
  EXPECT_NEAR((*q.Pop(20))[0], 105, 1e-6);
  EXPECT_NEAR((*q.Pop(44))[0], 129, 1e-6);
  EXPECT_FALSE(q.Pop(45).has_value());
  EXPECT_EQ(q.Remaining(45), 0);
}

TEST(ActionQueue, AverageBlendsOverlapAndKeepsTheRest) {
  ActionQueue q(2, std::make_unique<AverageBlend>(0.5));
  const ChunkLimits limits = Limits(2, -1000, 1000);
  q.Push(Checked(RawChunk(10, 2, 0.f, 1, 0), limits), 0);
  q.Push(Checked(RawChunk(10, 2, 100.f, 2, 5), limits), 5);
  // Step 5: old row 5 (5) with new row 0 (100); step 9: old 9 with new 104; then new only.
  EXPECT_NEAR((*q.Pop(5))[0], 52.5, 1e-6);
  EXPECT_NEAR((*q.Pop(9))[0], 56.5, 1e-6);
  EXPECT_NEAR((*q.Pop(10))[0], 105, 1e-6);
  EXPECT_NEAR((*q.Pop(10 + 4))[1], 109.01, 1e-5);
  EXPECT_FALSE(q.Pop(15).has_value());
}

TEST(ActionQueue, ChunkEntirelyInThePastIsUnused) {
  ActionQueue q(2, std::make_unique<LatestBlend>());
  const ChunkLimits limits = Limits(2);
  EXPECT_EQ(q.Push(Checked(RawChunk(5, 2, 0.f, 1, 0), limits), 40), 0);
  EXPECT_EQ(q.Remaining(40), 0);
  // A chunk claiming a future observation step leaves no gap in the queue.
  q.Push(Checked(RawChunk(5, 2, 0.f, 2, 40), limits), 40);
  EXPECT_EQ(q.Push(Checked(RawChunk(5, 2, 0.f, 3, 60), limits), 40), 0);
  EXPECT_EQ(q.Remaining(40), 5);
}

TEST(ActionQueue, RefillBelowTheThresholdOfTheLastChunkLength) {
  ActionQueue q(2, std::make_unique<LatestBlend>());
  EXPECT_TRUE(q.NeedsRefill(0, 0.5));
  q.Push(Checked(RawChunk(20, 2, 0.f, 1, 0), Limits(2)), 0);
  EXPECT_FALSE(q.NeedsRefill(0, 0.5));
  EXPECT_FALSE(q.NeedsRefill(10, 0.5));  // 10 left of 20: not below half
  EXPECT_TRUE(q.NeedsRefill(11, 0.5));
  EXPECT_FALSE(q.NeedsRefill(11, 0.0));
  EXPECT_FALSE(q.NeedsRefill(19, 0.0));
  EXPECT_TRUE(q.NeedsRefill(20, 0.0));  // empty: even refill 0 asks
  EXPECT_TRUE(q.NeedsRefill(0, 1.01));
  EXPECT_EQ(q.chunk_length(), 20);
  q.Clear();
  EXPECT_EQ(q.Remaining(0), 0);
  EXPECT_EQ(q.chunk_length(), 30);
}

TEST(ChunkGate, DropsLateChunksAndOldObservations) {
  ChunkGate gate(100);
  EXPECT_FALSE(gate.Admit(5, 99).has_value());
  EXPECT_EQ(gate.Admit(5, 101), ChunkReject::kLate);
  gate.Accepted(5);
  EXPECT_EQ(gate.Admit(5, 0), ChunkReject::kOldObservation);  // a duplicate answer
  EXPECT_EQ(gate.Admit(3, 0), ChunkReject::kOldObservation);
  EXPECT_FALSE(gate.Admit(6, 0).has_value());
  gate.Reset();
  EXPECT_FALSE(gate.Admit(1, 0).has_value());
}

TEST(BlendRule, NamesAndUnknownRule) {
  EXPECT_EQ((*MakeBlendRule("latest"))->name(), "latest");
  EXPECT_EQ((*MakeBlendRule("average"))->name(), "average");
  auto bad = MakeBlendRule("median");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("latest, average"), std::string::npos);
  EXPECT_EQ(ChunkRejectName(ChunkReject::kOutOfLimits), "out_of_limits");
}

}  // namespace
}  // namespace wla3::g1sim
