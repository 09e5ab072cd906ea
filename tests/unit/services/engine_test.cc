// PolicyEngine: latest observation per robot wins, several robots by key, bad input is
// an error status for that robot only, rejected chunks are never published, seeds are
// a pure function of the observation, RTC guides the next chunk of an episode.
#include "wla3/policy/engine.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <set>
#include <vector>

#include "test_util.h"
#include "wla3/policy/zero_policy.h"

namespace wla3::policy {
namespace {

using test::FnPolicy;
using test::GoodObservation;

struct Published {
  ChunkHeader h;
  ChunkOut c;
};

class RecordingSink final : public EngineSink {
 public:
  Status PublishChunk(const ChunkHeader& h, const ChunkOut& c) override {
    chunks.push_back({h, c});
    return Status::Ok();
  }
  void PublishTiming(const ChunkTimingRecord& t) override { timings.push_back(t); }
  std::vector<Published> chunks;
  std::vector<ChunkTimingRecord> timings;
};

const RobotStatus* Find(const EngineSnapshot& s, const std::string& robot) {
  for (const RobotStatus& r : s.robots)
    if (r.robot_id == robot) return &r;
  return nullptr;
}

void Drain(PolicyEngine& e) {
  while (e.ProcessOne(Deadline::InMillis(0))) {
  }
}

TEST(PolicyEngine, LatestObservationOfARobotWins) {
  FnPolicy policy(nullptr);
  RecordingSink sink;
  PolicyEngine engine(policy, EngineOptions{}, &sink);
  for (uint64_t seq = 1; seq <= 3; ++seq) engine.Submit(GoodObservation("a", seq, seq), 0);
  Drain(engine);
  ASSERT_EQ(sink.chunks.size(), 1u);
  EXPECT_EQ(sink.chunks[0].h.obs_seq, 3u);
  EXPECT_EQ(sink.chunks[0].h.obs_step, 3u);
  EXPECT_EQ(sink.chunks[0].h.seq, 1u);
  const EngineSnapshot s = engine.Snapshot();
  ASSERT_NE(Find(s, "a"), nullptr);
  EXPECT_EQ(Find(s, "a")->superseded, 2u);
  EXPECT_EQ(Find(s, "a")->observations, 3u);
  EXPECT_EQ(policy.calls, 1);
}

TEST(PolicyEngine, ServesSeveralRobotsByKeyInArrivalOrder) {
  FnPolicy policy(nullptr);
  RecordingSink sink;
  PolicyEngine engine(policy, EngineOptions{}, &sink);
  engine.Submit(GoodObservation("b", 7), 0);
  engine.Submit(GoodObservation("a", 1), 0);
  engine.Submit(GoodObservation("b", 8), 0);  // replaces b's waiting one, keeps b first
  Drain(engine);
  ASSERT_EQ(sink.chunks.size(), 2u);
  EXPECT_EQ(sink.chunks[0].h.robot_id, "b");
  EXPECT_EQ(sink.chunks[0].h.obs_seq, 8u);
  EXPECT_EQ(sink.chunks[1].h.robot_id, "a");
  // Chunk counters are per robot.
  engine.Submit(GoodObservation("a", 2), 0);
  Drain(engine);
  EXPECT_EQ(sink.chunks.back().h.seq, 2u);
  EXPECT_EQ(engine.Snapshot().chunks_published, 3u);
}

TEST(PolicyEngine, RefusesRobotsBeyondMaxRobots) {
  FnPolicy policy(nullptr);
  RecordingSink sink;
  EngineOptions o;
  o.max_robots = 2;
  PolicyEngine engine(policy, o, &sink);
  engine.Submit(GoodObservation("a", 1), 0);
  engine.Submit(GoodObservation("b", 1), 0);
  engine.Submit(GoodObservation("c", 1), 0);
  Drain(engine);
  EXPECT_EQ(sink.chunks.size(), 2u);
  EXPECT_EQ(engine.Snapshot().robots_refused, 1u);
  EXPECT_EQ(engine.Snapshot().observations_refused_by_reason,
            (std::map<std::string, uint64_t>{{"too_many_robots", 1}}));
  // A robot silent for longer than idle_forget_s makes room for a new one.
  const int64_t later = static_cast<int64_t>(31e9);
  engine.Submit(GoodObservation("b", 2), later);
  engine.Submit(GoodObservation("c", 2), later);
  Drain(engine);
  EXPECT_EQ(sink.chunks.back().h.robot_id, "c");
  EXPECT_EQ(Find(engine.Snapshot(), "a"), nullptr);
}

TEST(PolicyEngine, BadInputIsAnErrorForThatRobotWhileOthersAreServed) {
  FnPolicy policy(nullptr);
  RecordingSink sink;
  PolicyEngine engine(policy, EngineOptions{}, &sink);
  struct Case {
    std::string robot, code;
    std::function<void(Observation*)> spoil;
  };
  const std::vector<Case> cases = {
      {"tiny-image", "wrong_image_size",
       [](Observation* o) {
         o->images[0].height = o->images[0].width = kMinCameraSize - 1;
         o->images[0].data.resize(
             static_cast<size_t>(3 * (kMinCameraSize - 1) * (kMinCameraSize - 1)));
       }},
      {"no-head", "missing_camera", [](Observation* o) { o->images.erase(o->images.begin()); }},
      {"nan-state", "non_finite_state",
       [](Observation* o) { o->state[3] = std::numeric_limits<float>::quiet_NaN(); }},
      {"umi", "unknown_embodiment", [](Observation* o) { o->embodiment = "umi_gripper"; }},
  };
  const uint64_t version0 = engine.Snapshot().version;
  for (const Case& c : cases) {
    Observation o = GoodObservation(c.robot, 1);
    c.spoil(&o);
    engine.Submit(std::move(o), 0);
    engine.Submit(GoodObservation("good", sink.chunks.size() + 1), 0);
    Drain(engine);
  }
  const EngineSnapshot s = engine.Snapshot();
  for (const Case& c : cases) {
    const RobotStatus* r = Find(s, c.robot);
    ASSERT_NE(r, nullptr) << c.robot;
    EXPECT_FALSE(r->ok) << c.robot;
    EXPECT_EQ(r->error_code, c.code) << c.robot << ": " << r->error_detail;
    EXPECT_EQ(r->bad_observations, 1u);
    EXPECT_EQ(r->chunks_published, 0u);
  }
  EXPECT_TRUE(Find(s, "good")->ok);
  EXPECT_EQ(Find(s, "good")->chunks_published, cases.size());
  EXPECT_EQ(s.bad_observations, cases.size());
  EXPECT_EQ(s.observations_refused_by_reason,
            (std::map<std::string, uint64_t>{{"missing_camera", 1},
                                             {"non_finite_state", 1},
                                             {"unknown_embodiment", 1},
                                             {"wrong_image_size", 1}}));
  EXPECT_TRUE(s.failures_by_reason.empty());
  // Every published chunk has its latency counted, none of the refused observations.
  EXPECT_EQ(s.chunk_latency_ms.count(), cases.size());
  EXPECT_GT(s.version, version0);
  for (const Published& p : sink.chunks) EXPECT_EQ(p.h.robot_id, "good");
  // A good observation brings a robot back to ok.
  engine.Submit(GoodObservation("umi", 2), 0);
  Drain(engine);
  EXPECT_TRUE(Find(engine.Snapshot(), "umi")->ok);
}

TEST(PolicyEngine, RejectedChunksAreCountedAndNeverPublished) {
  int mode = 0;
  FnPolicy policy([&](const Observation&, const RtcGuide*, ChunkOut* c) {
    if (mode == 1) c->actions[5][2] = std::numeric_limits<float>::infinity();
    if (mode == 2) c->actions[0][15] = 0.5f;  // gripper beyond 0.08 m
    if (mode == 3) c->actions[0][0] += 1.0f;  // 1 rad from the current state
    if (mode == 4)
      for (int i = 10; i < 30; ++i) c->actions[i][1] += 0.4f;  // a step of 0.4 rad
  });
  RecordingSink sink;
  PolicyEngine engine(policy, EngineOptions{}, &sink);
  const std::vector<std::string> reasons = {"", "non_finite", "out_of_limits", "jump", "jump"};
  for (mode = 1; mode <= 4; ++mode) {
    engine.Submit(GoodObservation("r", static_cast<uint64_t>(mode)), 0);
    Drain(engine);
    ASSERT_FALSE(sink.timings.empty());
    EXPECT_TRUE(sink.timings.back().rejected);
    EXPECT_EQ(sink.timings.back().reject_reason, reasons[mode]);
    EXPECT_EQ(Find(engine.Snapshot(), "r")->error_code, "chunk_rejected");
    EXPECT_EQ(Find(engine.Snapshot(), "r")->last_reject_reason, reasons[mode]);
  }
  EXPECT_TRUE(sink.chunks.empty());
  EXPECT_EQ(engine.Snapshot().chunks_rejected, 4u);
  EXPECT_EQ(
      engine.Snapshot().chunks_rejected_by_reason,
      (std::map<std::string, uint64_t>{{"jump", 2}, {"non_finite", 1}, {"out_of_limits", 1}}));
  EXPECT_EQ(engine.Snapshot().chunk_latency_ms.count(), 0u);
  mode = 0;
  engine.Submit(GoodObservation("r", 9), 0);
  Drain(engine);
  ASSERT_EQ(sink.chunks.size(), 1u);
  EXPECT_TRUE(Find(engine.Snapshot(), "r")->ok);
  EXPECT_FALSE(sink.timings.back().rejected);
  EXPECT_GE(sink.timings.back().service_ms, sink.timings.back().infer_ms);
}

TEST(PolicyEngine, SeedsArePureFunctionsOfTheObservation) {
  FnPolicy policy(nullptr);
  RecordingSink sink;
  EngineOptions o;
  o.seed = 5;
  PolicyEngine engine(policy, o, &sink);
  engine.Submit(GoodObservation("a", 1), 0);
  Drain(engine);
  const uint64_t s1 = policy.last_seed;
  engine.Submit(GoodObservation("b", 1), 0);
  Drain(engine);
  EXPECT_NE(policy.last_seed, s1);
  PolicyEngine again(policy, o, &sink);
  again.Submit(GoodObservation("a", 1), 0);
  Drain(again);
  EXPECT_EQ(policy.last_seed, s1);
}

// An observation of simulated scene `scene` at `step`.
Observation SceneObservation(const std::string& robot, uint64_t seq, const std::string& scene,
                             uint32_t step) {
  Observation o = GoodObservation(robot, seq);
  o.scene_id = scene;
  o.step = step;
  return o;
}

// The seed the engine drew for `obs`.
uint64_t SeedOf(PolicyEngine& engine, const FnPolicy& policy, const Observation& obs) {
  engine.Submit(obs, 0);
  Drain(engine);
  return policy.last_seed;
}

TEST(PolicyEngine, ASimulatedEpisodeIsSeededByItsSceneAndStep) {
  // Another robot id, episode id and request number: the same scene and step draw the
  // same noise, so an evaluation repeats whichever robot, rank or run asks.
  FnPolicy policy(nullptr);
  RecordingSink sink;
  EngineOptions o;
  o.seed = 5;
  PolicyEngine engine(policy, o, &sink);
  const uint64_t s1 = SeedOf(engine, policy, SceneObservation("a", 1, "eraser/standard/1000", 15));
  Observation b = SceneObservation("b", 7, "eraser/standard/1000", 15);
  b.episode_id += 1;
  EXPECT_EQ(SeedOf(engine, policy, b), s1);
  b.step = 16;
  EXPECT_NE(SeedOf(engine, policy, b), s1);
  b.step = 15;
  b.scene_id = "eraser/standard/1001";
  EXPECT_NE(SeedOf(engine, policy, b), s1);
}

// A simulated robot asking for the same step again (its chunk was refused) draws new
// noise each time, while the first ask of a step keeps the scene-and-step seed, so an
// evaluation still repeats.
TEST(PolicyEngine, ASimulatedStepAskedAgainDrawsNewNoise) {
  FnPolicy policy(nullptr);
  RecordingSink sink;
  EngineOptions o;
  o.seed = 5;
  PolicyEngine engine(policy, o, &sink);
  std::set<uint64_t> seeds;
  for (uint64_t seq = 1; seq <= 3; ++seq)
    seeds.insert(SeedOf(engine, policy, SceneObservation("a", seq, "eraser/standard/1000", 15)));
  EXPECT_EQ(seeds.size(), 3u);
  // The next step's first ask, then step 15's first ask on another robot: the seeds of
  // a run that never had to ask again.
  const uint64_t step16 =
      SeedOf(engine, policy, SceneObservation("a", 4, "eraser/standard/1000", 16));
  FnPolicy fresh_policy(nullptr);
  PolicyEngine fresh(fresh_policy, o, &sink);
  EXPECT_EQ(SeedOf(fresh, fresh_policy, SceneObservation("b", 1, "eraser/standard/1000", 16)),
            step16);
  EXPECT_TRUE(seeds.count(
      SeedOf(fresh, fresh_policy, SceneObservation("b", 2, "eraser/standard/1000", 15))));
}

TEST(PolicyEngine, RealTimeChunkingGuidesTheNextChunkOfAnEpisode) {
  // The first chunk ramps joint 0 by 0.01 rad per row; the second, unguided, would
  // restart from the current state. With RTC the rows executed during inference follow
  // the first chunk exactly and later rows blend towards the new plan.
  int call = 0;
  FnPolicy policy([&](const Observation& obs, const RtcGuide*, ChunkOut* c) {
    ++call;
    for (int i = 0; i < 30; ++i)
      c->actions[i][0] = obs.state[0] + (call == 1 ? 0.01f * static_cast<float>(i) : -0.1f);
  });
  RecordingSink sink;
  EngineOptions o;
  o.rtc = true;
  PolicyEngine engine(policy, o, &sink);
  Observation first = GoodObservation("a", 1, /*step=*/0);
  const float s0 = first.state[0];
  engine.Submit(std::move(first), SteadyNanos());
  Drain(engine);
  EXPECT_FALSE(policy.last_guide_present);
  engine.Submit(GoodObservation("a", 2, /*step=*/10), SteadyNanos());
  Drain(engine);
  ASSERT_EQ(sink.chunks.size(), 2u);
  EXPECT_TRUE(policy.last_guide_present);
  EXPECT_TRUE(sink.timings.back().rtc_applied);
  const int d = sink.timings.back().rtc_delay_steps;
  EXPECT_GE(d, 1);
  EXPECT_LE(d, 5);  // in-process inference takes far less than 5 control steps
  const ChunkOut& c = sink.chunks[1].c;
  for (int i = 0; i < d; ++i) EXPECT_FLOAT_EQ(c.actions[i][0], s0 + 0.01f * (10 + i)) << i;
  // Rows past the previous chunk's end (row 20 on) are the new plan alone.
  for (int i = 20; i < 30; ++i) EXPECT_FLOAT_EQ(c.actions[i][0], s0 - 0.1f) << i;
  // In between, the weights fall monotonically: the rows move from old to new.
  for (int i = d + 1; i < 20; ++i) EXPECT_LE(c.actions[i][0], c.actions[i - 1][0] + 0.01f) << i;
  // A new episode starts unguided.
  engine.Submit(GoodObservation("a", 3, 0, /*episode=*/2), SteadyNanos());
  Drain(engine);
  EXPECT_FALSE(policy.last_guide_present);
}

TEST(ZeroComputePolicy, HoldsTheClampedCurrentStateAndSaysWhatItIs) {
  auto p = MakeZeroComputePolicy(ZeroComputeOptions{});
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ((*p)->metadata().kind, "zero-compute");
  EXPECT_EQ((*p)->metadata().flow_steps, 0);
  Observation o = GoodObservation("a", 1);
  o.state[15] = 0.09f;  // a gripper slightly beyond its limit
  ChunkOut c;
  bool guided = true;
  ASSERT_TRUE((*p)->Infer(o, 0, nullptr, &c, &guided).ok());
  EXPECT_FALSE(guided);
  EXPECT_EQ(c.horizon, 30);
  EXPECT_EQ(c.action_dim, 16);
  EXPECT_FLOAT_EQ(c.actions[29][3], o.state[3]);
  EXPECT_FLOAT_EQ(c.actions[0][15], 0.08f);
  EXPECT_TRUE(c.valid[29][15]);
  EXPECT_FALSE(c.valid[0][16]);
  OutputLimits lim;
  const Embodiment* e = FindEmbodiment("agibot_g1");
  lim.low = e->low;
  lim.high = e->high;
  lim.joint_dims = 14;
  EXPECT_FALSE(CheckChunk(c, o.state, lim, 16).has_value());
  EXPECT_FALSE(MakeZeroComputePolicy(ZeroComputeOptions{.embodiment = "robot_x"}).ok());
}

}  // namespace
}  // namespace wla3::policy
