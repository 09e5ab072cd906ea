// The GPM behind the policy engine, on a real checkpoint of a tiny untrained model:
// real-time chunking is applied inside the flow integration (the engine does not blend
// the finished chunk), it makes the chunk switch smooth, the first chunk of an episode
// is unguided, and the service's GPM options are checked.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "test_util.h"
#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/tokenizer.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/policy/checks.h"
#include "wla3/policy/embodiment.h"
#include "wla3/policy/engine.h"
#include "wla3/policy/gpm_policy.h"
#include "wla3/tensor/threading.h"

namespace wla3::policy {
namespace {

namespace gpm = models::gpm;
using test::GoodObservation;

class RecordingSink final : public EngineSink {
 public:
  Status PublishChunk(const ChunkHeader&, const ChunkOut& c) override {
    chunks.push_back(c);
    return Status::Ok();
  }
  void PublishTiming(const ChunkTimingRecord& t) override { timings.push_back(t); }
  std::vector<ChunkOut> chunks;
  std::vector<ChunkTimingRecord> timings;
};

// A gpm_post checkpoint of a small untrained baseline GPM whose G1 statistics centre
// its chunks on the middle of the joint ranges (where GoodObservation's state is) with
// a spread of 0.02 rad, so that its chunks pass the output checks.
std::string MakeCheckpoint(const std::string& dir) {
  gpm::GpmOptions o = gpm::GpmOptions::Preset("tiny").value();
  o.variant = gpm::Variant::kBaseline;
  o.phase = gpm::Phase::kPost;
  o.image_size = 16;
  o.dim = 32;
  o.expert_dim = 32;
  o.vlm_layers = 1;
  o.expert_layers = 2;
  o.max_words = 8;
  o.vocabulary = gpm::Tokenizer::Build({"put the eraser on the shelf"}).Serialize();
  nn::ParameterArena arena(3);
  gpm::GpmModel model(arena, o);
  const Embodiment* e = FindEmbodiment("agibot_g1");
  std::vector<float> mean(gpm::kActionDim, 0.0f), std_(gpm::kActionDim, 1.0f);
  for (int j = 0; j < 16; ++j) {
    mean[static_cast<size_t>(j)] = static_cast<float>(0.5 * (e->low[j] + e->high[j]));
    std_[static_cast<size_t>(j)] = j < 14 ? 0.02f : 0.002f;
  }
  const int g1 = gpm::EmbodimentIndex("agibot_g1");
  model.SetActionStatistics(g1, mean.data(), std_.data());
  model.SetStateStatistics(g1, mean.data(), std_.data());
  const std::string path = dir + "/gpm_post.ckpt";
  EXPECT_TRUE(nn::SaveCheckpoint(path, o.ConfigString(), arena, {}).ok());
  return path;
}

class GpmServicePolicy : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        (std::filesystem::temp_directory_path() / ("gpm_policy_test_" + std::to_string(::getpid())))
            .string();
    std::filesystem::create_directories(dir_);
    options_.checkpoint = MakeCheckpoint(dir_);
    options_.flow_steps = 8;
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  // Two observations of one episode, at steps 0 and `step`; returns the two chunks.
  std::vector<ChunkOut> TwoChunks(bool rtc, uint32_t step, RecordingSink* sink) {
    auto p = LoadGpmPolicy(options_);
    EXPECT_TRUE(p.ok()) << p.status().ToString();
    if (!p.ok()) return {};
    EngineOptions eo;
    eo.rtc = rtc;
    PolicyEngine engine(**p, eo, sink);
    engine.Submit(GoodObservation("a", 1, 0), SteadyNanos());
    EXPECT_TRUE(engine.ProcessOne(Deadline::InMillis(0)));
    engine.Submit(GoodObservation("a", 2, step), SteadyNanos());
    EXPECT_TRUE(engine.ProcessOne(Deadline::InMillis(0)));
    EXPECT_EQ(sink->chunks.size(), 2u);
    return sink->chunks;
  }

  std::string dir_;
  GpmPolicyOptions options_;
};

// Largest |next[row] - prev[shift + row]| over the 16 G1 coordinates.
float Gap(const ChunkOut& next, const ChunkOut& prev, int shift, int row) {
  float m = 0;
  for (int j = 0; j < 16; ++j)
    m = std::max(m, std::fabs(next.actions[row][j] - prev.actions[shift + row][j]));
  return m;
}

TEST_F(GpmServicePolicy, RtcGuidesTheIntegrationAndSmoothsTheSwitch) {
  const uint32_t step = 5;  // the robot executed 5 rows of the first chunk
  RecordingSink with, without;
  const std::vector<ChunkOut> a = TwoChunks(/*rtc=*/true, step, &with);
  const std::vector<ChunkOut> b = TwoChunks(/*rtc=*/false, step, &without);
  ASSERT_EQ(a.size(), 2u);
  ASSERT_EQ(b.size(), 2u);
  ASSERT_EQ(with.timings.size(), 2u);
  EXPECT_FALSE(with.timings[0].rtc_applied);  // a new episode starts unguided
  EXPECT_TRUE(with.timings[1].rtc_applied);   // applied by the GPM itself
  EXPECT_FALSE(without.timings[1].rtc_applied);
  const int d = with.timings[1].rtc_delay_steps;
  ASSERT_GE(d, 1);
  // Both runs draw the same noise (same seed, robot, episode, observation): the first
  // chunks are equal, the second ones differ only by the guidance.
  for (int j = 0; j < 16; ++j) EXPECT_NEAR(a[0].actions[7][j], b[0].actions[7][j], 1e-5f);
  // The robot switches to the new chunk at row d: how far is it from the old plan?
  const float jump_rtc = Gap(a[1], a[0], static_cast<int>(step), d);
  const float jump_free = Gap(b[1], b[0], static_cast<int>(step), d);
  std::printf("switch jump at row %d: %.5f rad without RTC, %.5f with\n", d, jump_free, jump_rtc);
  EXPECT_GT(jump_free, 0.01f);
  EXPECT_LT(jump_rtc, 0.25f * jump_free);
  // Guidance inside the integration, not the engine's blend: a blend with weight 1 would
  // copy the guided rows exactly; the guided flow only comes close to them.
  bool any_difference = false;
  for (int i = 0; i < d; ++i)
    for (int j = 0; j < 16; ++j)
      any_difference |= a[1].actions[i][j] != a[0].actions[static_cast<int>(step) + i][j];
  EXPECT_TRUE(any_difference);
}

TEST_F(GpmServicePolicy, RunsOnTheConfiguredIntraOpThreads) {
  options_.threads = 1;
  auto p = LoadGpmPolicy(options_);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  tensor::SetNumThreads(2);  // whatever the thread had before, Infer applies `threads`
  ChunkOut out;
  bool guided = true;
  ASSERT_TRUE((*p)->Infer(GoodObservation("a", 1), 9, nullptr, &out, &guided).ok());
  EXPECT_FALSE(guided);  // no guide, nothing applied
  EXPECT_EQ(tensor::NumThreads(), 1);
  EXPECT_EQ(out.horizon, 30);
  EXPECT_EQ(out.action_dim, 16);
}

// Served from the checkpoint alone: the 16 px model takes the simulator's 64 px
// cameras, 32 px ones and cameras of different sizes, with no option naming a size, and
// its metadata says the size it computes at.
TEST_F(GpmServicePolicy, TakesItsSizeFromTheCheckpointAndAnswersAnyCameraSize) {
  auto p = LoadGpmPolicy(options_);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ((*p)->metadata().image_height, 16);
  EXPECT_EQ((*p)->metadata().image_width, 16);
  for (const std::vector<int>& sizes :
       std::vector<std::vector<int>>{{64, 64, 64}, {32, 32, 32}, {64, 32, 48}}) {
    Observation o = GoodObservation("a", 1);
    int cam = 0;
    for (CameraImage& im : o.images) {
      if (im.encoding != "rgb8") continue;
      const int size = sizes[static_cast<size_t>(cam++)];
      im.height = im.width = size;
      im.data.assign(static_cast<size_t>(size * size * 3), 90);
    }
    ASSERT_FALSE(CheckObservation(o, (*p)->metadata()).has_value());
    ChunkOut out;
    bool guided = false;
    ASSERT_TRUE((*p)->Infer(o, 9, nullptr, &out, &guided).ok()) << sizes[0];
    EXPECT_EQ(out.horizon, 30);
    for (int j = 0; j < 16; ++j) EXPECT_TRUE(std::isfinite(out.actions[0][j]));
  }
}

TEST_F(GpmServicePolicy, RefusesBadOptions) {
  GpmPolicyOptions o = options_;
  o.threads = 0;
  EXPECT_NE(LoadGpmPolicy(o).status().ToString().find("threads"), std::string::npos);
  o = options_;
  o.rtc_max_guidance = 0.0f;
  EXPECT_NE(LoadGpmPolicy(o).status().ToString().find("rtc_max_guidance"), std::string::npos);
  o = options_;
  o.flow_steps = 0;
  EXPECT_NE(LoadGpmPolicy(o).status().ToString().find("flow_steps"), std::string::npos);
}

}  // namespace
}  // namespace wla3::policy
