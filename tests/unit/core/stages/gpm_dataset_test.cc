// GpmTrainModel's batch composition: which (episode, step) each global sample draws,
// with and without per-family weights (core/stages/include/wla3/stages/gpm_dataset.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <set>

#include "wla3/jobs/stage_schema.h"
#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/tokenizer.h"
#include "wla3/stages/gpm_dataset.h"
#include "wla3/tensor/rng.h"

namespace wla3::stages {
namespace {

using gpm::PolicyEpisode;

// Candidate drawing reads only an episode's embodiment and length.
PolicyEpisode Bare(const std::string& embodiment, int steps) {
  PolicyEpisode ep;
  ep.embodiment = embodiment;
  ep.steps = steps;
  return ep;
}

gpm::GpmOptions TinyBaseline() {
  gpm::GpmOptions o = gpm::GpmOptions::Preset("tiny").value();
  o.variant = gpm::Variant::kBaseline;
  o.image_size = 16;
  o.dim = o.expert_dim = 32;
  o.vlm_layers = o.expert_layers = 1;
  o.max_words = 8;
  o.sla_dim = 1;
  o.vocabulary = gpm::Tokenizer::Build({"put the eraser on the shelf"}).Serialize();
  return o;
}

constexpr int64_t kBatch = 64, kSteps = 200;

// Share of the kSteps x kBatch draws that land in each embodiment family, and how often
// each (episode, step) was drawn.
struct Draws {
  std::array<double, gpm::kNumEmbodiments> share{};
  std::map<std::pair<int, int>, int> visits;
};
Draws Draw(const std::vector<PolicyEpisode>& eps, const FamilyWeights& w) {
  nn::ParameterArena arena(1);
  gpm::GpmModel model(arena, TinyBaseline());
  GpmTrainModel trainer(&eps, &model, &arena, 17, kBatch, {.family_weights = w});
  Draws d;
  for (int64_t s = 0; s < kSteps; ++s) {
    for (int64_t k = 0; k < kBatch; ++k) {
      const auto c = trainer.Candidate(s, k);
      d.share[static_cast<size_t>(eps[static_cast<size_t>(c.first)].embodiment_index())] +=
          1.0 / (kSteps * kBatch);
      ++d.visits[c];
    }
  }
  return d;
}

const std::vector<PolicyEpisode> kMixed = {Bare("agibot_g1", 20), Bare("human_hand", 200),
                                           Bare("human_hand", 200), Bare("umi_gripper", 100)};

TEST(GpmFamilyWeights, WithoutWeightsEveryRecordedStepIsEquallyLikelyAsBefore) {
  nn::ParameterArena arena(1);
  gpm::GpmModel model(arena, TinyBaseline());
  GpmTrainModel trainer(&kMixed, &model, &arena, 17, kBatch);
  // The draw is the one jobs trained with before family weights existed, bit for bit.
  std::vector<std::pair<int, int>> all;
  for (size_t e = 0; e < kMixed.size(); ++e)
    for (int t = 0; t < kMixed[e].steps; ++t) all.emplace_back(static_cast<int>(e), t);
  for (int64_t s = 0; s < 5; ++s)
    for (int64_t k = 0; k < kBatch; ++k)
      EXPECT_EQ(trainer.Candidate(s, k),
                all[tensor::HashCounter(17, static_cast<uint64_t>(s * kBatch + k)) % all.size()]);
  const Draws d = Draw(kMixed, {});
  EXPECT_NEAR(d.share[0], 20.0 / 520, 0.01);  // g1's share of the frames
  EXPECT_NEAR(d.share[1], 400.0 / 520, 0.02);
}

TEST(GpmFamilyWeights, EachFamilyFillsItsShareAndEveryStepOfItIsVisited) {
  const Draws d = Draw(kMixed, ParseFamilyWeights("g1=2,human=1,umi=1").value());
  EXPECT_NEAR(d.share[0], 0.50, 0.02);
  EXPECT_NEAR(d.share[1], 0.25, 0.02);
  EXPECT_NEAR(d.share[2], 0.25, 0.02);
  // Half of 12800 draws over g1's 20 steps: each step about 320 times.
  for (int t = 0; t < 20; ++t) {
    const auto it = d.visits.find({0, t});
    ASSERT_NE(it, d.visits.end()) << "g1 step " << t << " never drawn";
    EXPECT_NEAR(it->second, 320, 90) << "g1 step " << t;
  }
}

TEST(GpmFamilyWeights, UnnamedAndAbsentFamiliesGetNothingAndTheRestShare) {
  // Only g1 named: every sample is a g1 one.
  EXPECT_NEAR(Draw(kMixed, ParseFamilyWeights("g1=1").value()).share[0], 1.0, 1e-12);
  // umi is weighted but has no episodes: g1 and human split the batch 1:1.
  const std::vector<PolicyEpisode> no_umi = {Bare("agibot_g1", 30), Bare("human_hand", 300)};
  const Draws d = Draw(no_umi, ParseFamilyWeights("g1=1,human=1,umi=5").value());
  EXPECT_NEAR(d.share[0], 0.5, 0.02);
  EXPECT_NEAR(d.share[1], 0.5, 0.02);
  EXPECT_EQ(d.share[2], 0.0);
}

// Expert takeovers (DAgger data) fill takeover_share of each batch however many frames
// they have, the demonstrations the rest by family weights; without a share (-1) they
// are drawn like any episode, by their frames.
TEST(GpmTakeoverShare, TakeoversFillTheirShareWhateverTheirFrames) {
  PolicyEpisode t1 = Bare("agibot_g1", 300), t2 = Bare("agibot_g1", 300);
  t1.takeover_step = 30;
  t2.takeover_step = 70;
  const std::vector<PolicyEpisode> eps = {Bare("agibot_g1", 100), Bare("human_hand", 100), t1, t2};
  auto takeover_fraction = [&](double share, const std::string& weights) {
    nn::ParameterArena arena(1);
    gpm::GpmModel model(arena, TinyBaseline());
    GpmTrainModel trainer(
        &eps, &model, &arena, 17, kBatch,
        {.family_weights = ParseFamilyWeights(weights).value(), .takeover_share = share});
    double n = 0, human = 0;
    std::set<std::pair<int, int>> seen;
    for (int64_t s = 0; s < kSteps; ++s)
      for (int64_t k = 0; k < kBatch; ++k) {
        const auto c = trainer.Candidate(s, k);
        n += c.first >= 2;
        human += c.first == 1;
        seen.insert(c);
      }
    if (share > 0) {
      for (int t = 0; t < 300; t += 37) {
        EXPECT_TRUE(seen.count({3, t})) << "takeover step " << t;
      }
    }
    return std::make_pair(n / (kSteps * kBatch), human / (kSteps * kBatch));
  };
  // No split: the takeovers' 600 of 800 frames.
  EXPECT_NEAR(takeover_fraction(-1, "").first, 0.75, 0.02);
  // A quarter of each batch, the demos' three quarters split by their frames (1:1 here)...
  const auto quarter = takeover_fraction(0.25, "");
  EXPECT_NEAR(quarter.first, 0.25, 0.02);
  EXPECT_NEAR(quarter.second, 0.375, 0.02);
  // ... or by family weights (g1 only: no human sample at all).
  const auto g1 = takeover_fraction(0.25, "g1=1");
  EXPECT_NEAR(g1.first, 0.25, 0.02);
  EXPECT_EQ(g1.second, 0.0);
  EXPECT_EQ(takeover_fraction(0, "").first, 0.0);
  GpmSampling bad;
  bad.takeover_share = 1.5;
  EXPECT_FALSE(bad.Validate(16).ok());
}

// The stage option is checked against the data it will draw from.
TEST(GpmTakeoverShare, TheStageOptionIsRefusedWhenTheDataCannotFillIt) {
  const jobs::StageSchema* schema = jobs::FindStageSchema("gpm_post");
  ASSERT_NE(schema, nullptr);
  jobs::StageOptions o;
  for (const jobs::OptionSchema& opt : schema->options) o.Set(opt.name, opt.DefaultFor("tiny"));
  PolicyEpisode taken = Bare("agibot_g1", 50);
  taken.takeover_step = 40;
  const std::vector<PolicyEpisode> demos = {Bare("agibot_g1", 50)}, takeovers = {taken};
  EXPECT_EQ(ReadGpmSampling(o, demos, 16, "gpm_post").value().takeover_share, -1);
  o.Set("takeover_share", 0.25);
  Expected<GpmSampling> none = ReadGpmSampling(o, demos, 16, "gpm_post");
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("no episode of the data is an expert takeover"),
            std::string::npos)
      << none.status().ToString();
  Expected<GpmSampling> only = ReadGpmSampling(o, takeovers, 16, "gpm_post");
  ASSERT_FALSE(only.ok());
  EXPECT_NE(only.status().message().find("no demonstration"), std::string::npos);
  std::vector<PolicyEpisode> both = demos;
  both.push_back(taken);
  EXPECT_EQ(ReadGpmSampling(o, both, 16, "gpm_post").value().takeover_share, 0.25);
  o.Set("takeover_share", 1.0);
  EXPECT_TRUE(ReadGpmSampling(o, takeovers, 16, "gpm_post").ok());
}

TEST(GpmFamilyWeights, ParsingNamesTheBadEntry) {
  EXPECT_TRUE(ParseFamilyWeights("").value().empty());
  const FamilyWeights w = ParseFamilyWeights("umi=0.5,g1=3").value();
  EXPECT_EQ(w.weight, (std::vector<double>{3.0, 0.0, 0.5}));
  for (const auto& [text, named] :
       std::vector<std::pair<std::string, std::string>>{{"robot=1", "'robot=1'"},
                                                        {"g1", "'g1'"},
                                                        {"g1=-1", "'-1'"},
                                                        {"g1=nan", "'nan'"},
                                                        {"g1=2x", "'2x'"},
                                                        {"g1=1,g1=2", "g1 named twice"},
                                                        {"g1=0,human=0", "every weight is 0"}}) {
    const Expected<FamilyWeights> bad = ParseFamilyWeights(text);
    ASSERT_FALSE(bad.ok()) << text;
    EXPECT_EQ(bad.status().code(), Code::kInvalidArgument);
    EXPECT_NE(bad.status().ToString().find(named), std::string::npos) << bad.status().ToString();
  }
  // A positive weight only on families without episodes is refused before training.
  const std::vector<PolicyEpisode> human_only = {Bare("human_hand", 10)};
  const Status none =
      GpmTrainModel::CheckFamilyWeights(human_only, ParseFamilyWeights("g1=1").value());
  EXPECT_EQ(none.code(), Code::kFailedPrecondition);
  EXPECT_TRUE(GpmTrainModel::CheckFamilyWeights(human_only, {}).ok());
}

GpmSampling Shift(int px) {
  GpmSampling s;
  s.shift_px = px;
  return s;
}
GpmSampling Colour(float c) {
  GpmSampling s;
  s.colour_jitter = c;
  return s;
}

// A batch of one sample whose head frame is a gradient (value = x / 16 + y / 256) and
// whose other cameras are absent.
gpm::GpmBatch GradientBatch(const gpm::GpmOptions& o) {
  gpm::GpmBatch b(o, 1);
  b.camera_present = {1.0f, 0.0f, 0.0f};
  const int64_t S = o.image_size;
  for (int ch = 0; ch < 3; ++ch)
    for (int64_t y = 0; y < S; ++y)
      for (int64_t x = 0; x < S; ++x)
        b.images[0][static_cast<size_t>((ch * S + y) * S + x)] = x / 16.0f + y / 256.0f;
  return b;
}

TEST(GpmAugment, ShiftMovesEachFramePixelsWithinTheBoundAndRepeatsTheEdge) {
  const gpm::GpmOptions o = TinyBaseline();
  const int64_t S = o.image_size;
  const gpm::GpmBatch before = GradientBatch(o);
  std::set<std::pair<int, int>> shifts;
  for (uint64_t seed = 0; seed < 64; ++seed) {
    gpm::GpmBatch b = before;
    AugmentGpmSample(Shift(2), seed, S, &b, 0);
    // The frame is the original moved by (dx, dy): recover them from one interior pixel.
    const float v = b.images[0][static_cast<size_t>(8 * S + 8)];
    const int dx = 8 - static_cast<int>(std::lround(std::floor(v * 16.0f)));
    const int dy = 8 - static_cast<int>(std::lround((v - (8 - dx) / 16.0f) * 256.0f));
    ASSERT_LE(std::abs(dx), 2);
    ASSERT_LE(std::abs(dy), 2);
    shifts.insert({dx, dy});
    for (int ch = 0; ch < 3; ++ch)
      for (int64_t y = 0; y < S; ++y)
        for (int64_t x = 0; x < S; ++x) {
          const int64_t sx = std::clamp<int64_t>(x - dx, 0, S - 1);
          const int64_t sy = std::clamp<int64_t>(y - dy, 0, S - 1);
          ASSERT_EQ(b.images[0][static_cast<size_t>((ch * S + y) * S + x)],
                    before.images[0][static_cast<size_t>((ch * S + sy) * S + sx)]);
        }
    // Absent cameras stay untouched.
    EXPECT_EQ(b.images[1], before.images[1]);
  }
  EXPECT_GT(shifts.size(), 15u);  // of the 25 possible shifts, most are drawn
}

TEST(GpmAugment, ColourJitterScalesChannelsWithinTheBoundAndNothingIsTheIdentity) {
  const gpm::GpmOptions o = TinyBaseline();
  const int64_t S = o.image_size;
  const gpm::GpmBatch before = GradientBatch(o);
  gpm::GpmBatch same = before;
  AugmentGpmSample({}, 3, S, &same, 0);
  EXPECT_EQ(same.images[0], before.images[0]);
  for (uint64_t seed = 0; seed < 16; ++seed) {
    gpm::GpmBatch b = before;
    AugmentGpmSample(Colour(0.2f), seed, S, &b, 0);
    EXPECT_NE(b.images[0], before.images[0]);
    for (size_t j = 0; j < b.images[0].size(); ++j) {
      const float x = before.images[0][j], y = b.images[0][j];
      ASSERT_GE(y, 0.0f);
      ASSERT_LE(y, 1.0f);
      // gain in [0.8, 1.2], offset in [-0.1, 0.1], then clipped
      ASSERT_LE(y, std::min(1.0f, 1.2f * x + 0.1f) + 1e-6f);
      ASSERT_GE(y, std::max(0.0f, 0.8f * x - 0.1f) - 1e-6f);
    }
  }
  EXPECT_FALSE(Shift(8).Validate(16).ok());  // half the frame
  GpmSampling too_bright;
  too_bright.brightness_jitter = 1.5f;
  EXPECT_FALSE(too_bright.Validate(16).ok());
  EXPECT_TRUE(Shift(7).Validate(16).ok());
  EXPECT_FALSE(Colour(1.5f).Validate(16).ok());
}

// Brightness jitter scales every channel of a sample by one gain within the bound: the
// channels' ratios (the hue) stay those of the frame, unlike the colour jitter's.
TEST(GpmAugment, BrightnessJitterScalesEveryChannelByOneGainWithinTheBound) {
  const gpm::GpmOptions o = TinyBaseline();
  const int64_t S = o.image_size;
  gpm::GpmBatch before(o, 1);
  before.camera_present = {1.0f, 1.0f, 0.0f};
  for (int cam = 0; cam < 2; ++cam)
    for (int ch = 0; ch < 3; ++ch)
      for (int64_t j = 0; j < S * S; ++j)  // channel ratios 1 : 2 : 3, at most 0.6
        before.images[static_cast<size_t>(cam)][static_cast<size_t>(ch * S * S + j)] =
            0.2f * (ch + 1) * (0.5f + 0.5f * static_cast<float>(j % S) / S);
  GpmSampling bright;
  bright.brightness_jitter = 0.4f;
  std::set<int> gains;
  for (uint64_t seed = 0; seed < 32; ++seed) {
    gpm::GpmBatch b = before;
    AugmentGpmSample(bright, seed, S, &b, 0);
    const float gain = b.images[0][0] / before.images[0][0];
    ASSERT_GE(gain, 0.6f - 1e-5f);
    ASSERT_LE(gain, 1.4f + 1e-5f);
    gains.insert(static_cast<int>(std::lround(gain * 100)));
    for (int cam = 0; cam < 2; ++cam)
      for (size_t j = 0; j < b.images[0].size(); ++j) {
        const float x = before.images[static_cast<size_t>(cam)][j];
        ASSERT_NEAR(b.images[static_cast<size_t>(cam)][j], std::min(1.0f, gain * x), 1e-5f)
            << "camera " << cam << " value " << j;
      }
  }
  EXPECT_GT(gains.size(), 10u);  // the gain is drawn, not fixed
}

}  // namespace
}  // namespace wla3::stages
