// GPM inference: the once-per-observation integration (GpmModel::Sample) against the
// straightforward one (SampleReference), and real-time chunking as guided inpainting
// (InferenceOptions::rtc) on a real checkpoint of a tiny untrained model.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <string_view>

#include "wla3/models/gpm/data.h"
#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/inference.h"
#include "wla3/models/gpm/tokenizer.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/tensor/rng.h"

namespace wla3::models::gpm {
namespace {

const std::vector<std::string> kInstructions = {"place the eraser on the shelf",
                                                "move the book to the bookshelf"};

GpmOptions Tiny(Variant v, Phase p) {
  GpmOptions o = GpmOptions::Preset("tiny").value();
  o.variant = v;
  o.phase = p;
  o.image_size = 16;
  o.dim = 32;
  o.expert_dim = 32;
  o.vlm_layers = 1;
  o.expert_layers = 2;
  o.max_words = 8;
  o.sla_dim = 8;
  o.vocabulary = Tokenizer::Build(kInstructions).Serialize();
  o.world_model.image_size = 16;
  o.world_model.dim = 32;
  o.world_model.layers = 1;
  o.world_model.feature_dim = 8;
  o.world_model.horizon = 2;
  o.world_model.max_words = 8;
  o.world_model.vocabulary = o.vocabulary;
  return o;
}

// A batch of `n` samples with random frames, state and noise; sample 1 lacks its head
// camera (so the keep-mask matters) and has a shorter instruction.
GpmBatch RandomBatch(const GpmOptions& o, int64_t n, uint64_t seed) {
  GpmBatch b(o, n);
  tensor::Rng rng(seed);
  for (auto& im : b.images)
    for (float& v : im) v = rng.Uniform();
  for (int64_t i = 0; i < n; ++i) {
    for (int s = 0; s < kNumCameraSlots; ++s)
      b.camera_present[static_cast<size_t>(i * kNumCameraSlots + s)] = (i == 1 && s == 0) ? 0 : 1;
    const int words = i == 1 ? 3 : o.max_words;
    for (int j = 0; j < words; ++j)
      b.words[static_cast<size_t>(i * o.max_words + j)] =
          2 + static_cast<int64_t>(rng.NextU64() % 6);
  }
  for (float& v : b.state) v = rng.Normal();
  for (float& v : b.noise) v = rng.Normal();
  return b;
}

float MaxDiff(const std::vector<float>& x, const std::vector<float>& y) {
  EXPECT_EQ(x.size(), y.size());
  float m = 0;
  for (size_t i = 0; i < x.size() && i < y.size(); ++i) m = std::max(m, std::fabs(x[i] - y[i]));
  return m;
}

TEST(GpmSample, OncePerObservationPathMatchesTheStraightforwardPath) {
  for (Variant v : {Variant::kBaseline, Variant::kLacwm, Variant::kLara, Variant::kFull}) {
    for (Phase p : {Phase::kMid, Phase::kPost}) {
      GpmOptions o = Tiny(v, p);
      nn::ParameterArena arena(11);
      GpmModel model(arena, o);
      const GpmBatch b = RandomBatch(o, 2, 3);
      for (int steps : {1, 5}) {
        const std::vector<float> fast = model.Sample(b, steps).ToVector();
        const std::vector<float> ref = model.SampleReference(b, steps).ToVector();
        ASSERT_EQ(static_cast<size_t>(2 * kChunkSteps * o.chunk_width()), fast.size());
        float scale = 0;
        for (float x : ref) scale = std::max(scale, std::fabs(x));
        // The same ops in the same order: equal up to float round-off (docs/gpm.md).
        EXPECT_LT(MaxDiff(fast, ref), 1e-5f * std::max(1.0f, scale))
            << VariantName(v) << " " << PhaseName(p) << " steps " << steps;
        for (float x : fast) ASSERT_TRUE(std::isfinite(x));
      }
    }
  }
}

TEST(GpmSample, AllZeroGuideWeightsLeaveTheSampleUnchanged) {
  GpmOptions o = Tiny(Variant::kLara, Phase::kPost);
  nn::ParameterArena arena(5);
  GpmModel model(arena, o);
  const GpmBatch b = RandomBatch(o, 2, 8);
  SampleGuide g;
  g.target.assign(b.noise.size(), 3.0f);
  g.weight.assign(b.noise.size(), 0.0f);
  EXPECT_LT(MaxDiff(model.Sample(b, 6, &g).ToVector(), model.Sample(b, 6).ToVector()), 1e-5f);
}

std::string TempDir(const std::string& name) {
  const std::string d = (std::filesystem::temp_directory_path() /
                         ("inference_test_" + name + "_" + std::to_string(::getpid())))
                            .string();
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

// RTC's soft mask (Black et al. 2025) for R guided rows and delay d, as the policy
// service computes it (services/include/wla3/policy/rtc.h).
std::vector<float> SoftMask(int rows, int d) {
  std::vector<float> w(static_cast<size_t>(rows));
  for (int i = 0; i < rows; ++i) {
    const double c = static_cast<double>(rows - i) / static_cast<double>(rows - d + 1);
    w[static_cast<size_t>(i)] =
        i < d ? 1.0f : static_cast<float>(c * (std::exp(c) - 1.0) / (std::exp(1.0) - 1.0));
  }
  return w;
}

class GpmRtc : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = TempDir("rtc");
    GpmOptions o = Tiny(Variant::kLara, Phase::kPost);
    nn::ParameterArena arena(4);
    GpmModel model(arena, o);
    // Statistics of a G1-like dataset: actions around 0.3 rad with 0.2 rad spread.
    std::vector<float> mean(kActionDim, 0.3f), std_(kActionDim, 0.2f);
    model.SetActionStatistics(EmbodimentIndex("agibot_g1"), mean.data(), std_.data());
    const std::string path = dir_ + "/gpm_post.ckpt";
    ASSERT_TRUE(nn::SaveCheckpoint(path, o.ConfigString(), arena, {}).ok());
    Expected<std::unique_ptr<GpmPolicy>> p = GpmPolicy::Load(path);
    ASSERT_TRUE(p.ok()) << p.status().ToString();
    policy_ = std::move(*p);
    obs_.embodiment = "agibot_g1";
    obs_.instruction = "place the eraser on the shelf";
    obs_.state.assign(16, 0.1f);
    for (const char* cam : {"head", "hand_left", "hand_right"}) {
      PolicyImage im{cam, 20, 20, std::vector<uint8_t>(20 * 20 * 3)};
      for (size_t i = 0; i < im.rgb.size(); ++i) im.rgb[i] = static_cast<uint8_t>(i * 13 + cam[1]);
      obs_.images.push_back(im);
    }
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  PolicyChunk Predict(const InferenceOptions& io) {
    Expected<PolicyChunk> c = policy_->Predict(obs_, io);
    EXPECT_TRUE(c.ok()) << c.status().ToString();
    return c.ok() ? *c : PolicyChunk{};
  }

  std::string dir_;
  std::unique_ptr<GpmPolicy> policy_;
  PolicyObservation obs_;
};

// Largest |new[i] - prev[shift + i]| over joints and the rows [begin, end).
float RowGap(const PolicyChunk& next, const PolicyChunk& prev, int shift, int begin, int end) {
  float m = 0;
  for (int i = begin; i < end; ++i)
    for (int j = 0; j < next.action_dim; ++j)
      m = std::max(m,
                   std::fabs(next.native[static_cast<size_t>(i * next.action_dim + j)] -
                             prev.native[static_cast<size_t>((shift + i) * prev.action_dim + j)]));
  return m;
}

TEST_F(GpmRtc, GuidedChunkContinuesThePreviousChunkAtTheSwitch) {
  const int shift = 4, d = 3, flow_steps = 10;  // 4 rows executed, 3 more during inference
  const PolicyChunk prev = Predict({.flow_steps = flow_steps, .seed = 1});
  const int rows = kChunkSteps - shift;
  InferenceOptions guided{.flow_steps = flow_steps, .seed = 2};
  guided.rtc.weight = SoftMask(rows, d);
  guided.rtc.target.assign(prev.native.begin() + shift * prev.action_dim, prev.native.end());
  const PolicyChunk free = Predict({.flow_steps = flow_steps, .seed = 2});
  const PolicyChunk next = Predict(guided);
  // The robot executes rows [0, d) of the old chunk during inference and switches to row
  // d of the new one: the jump at the switch is |new[d] - old[shift + d]|.
  const float jump_free = RowGap(free, prev, shift, d, d + 1);
  const float jump_rtc = RowGap(next, prev, shift, d, d + 1);
  const float prefix_free = RowGap(free, prev, shift, 0, d);
  const float prefix_rtc = RowGap(next, prev, shift, 0, d);
  std::printf("switch jump: %.4f without RTC, %.4f with; prefix gap %.4f vs %.4f (rad)\n",
              jump_free, jump_rtc, prefix_free, prefix_rtc);
  EXPECT_GT(jump_free, 0.2f);  // two seeds of the untrained model: unrelated chunks
  EXPECT_LT(jump_rtc, 0.25f * jump_free);
  EXPECT_LT(prefix_rtc, 0.25f * prefix_free);
  // Beyond the overlap the new chunk is free: no target, so it is not pinned to anything.
  for (float v : next.native) ASSERT_TRUE(std::isfinite(v));
  EXPECT_EQ(free.native.size(), next.native.size());
}

TEST_F(GpmRtc, WithoutAPreviousChunkGuidanceIsANoOp) {
  const PolicyChunk plain = Predict({.flow_steps = 6, .seed = 3});
  InferenceOptions io{.flow_steps = 6, .seed = 3};
  io.rtc.max_guidance = 7.0f;  // no rows: nothing to guide whatever the gain
  const PolicyChunk none = Predict(io);
  EXPECT_LT(MaxDiff(plain.native, none.native), 1e-5f);
  EXPECT_LT(MaxDiff(plain.latents, none.latents), 1e-5f);
}

// The initial noise's scale: at 0 the chunk no longer depends on the noise seed; at 1
// it does; 0.5 lies between (its chunk differs from both); out of [0, 2] is refused.
TEST_F(GpmRtc, NoiseScaleZeroGivesTheSameChunkWhateverTheSeed) {
  InferenceOptions a{.flow_steps = 6, .seed = 3}, b{.flow_steps = 6, .seed = 4};
  EXPECT_GT(MaxDiff(Predict(a).native, Predict(b).native), 1e-4f);
  a.noise_scale = b.noise_scale = 0.0f;
  const PolicyChunk zero = Predict(a);
  EXPECT_LT(MaxDiff(zero.native, Predict(b).native), 1e-6f);
  InferenceOptions half{.flow_steps = 6, .seed = 3};
  half.noise_scale = 0.5f;
  const PolicyChunk h = Predict(half);
  EXPECT_GT(MaxDiff(h.native, zero.native), 1e-5f);
  EXPECT_GT(MaxDiff(h.native, Predict({.flow_steps = 6, .seed = 3}).native), 1e-5f);
  for (float bad : {-0.1f, 2.5f, std::nanf("")}) {
    InferenceOptions io;
    io.noise_scale = bad;
    Expected<PolicyChunk> c = policy_->Predict(obs_, io);
    ASSERT_FALSE(c.ok()) << bad;
    EXPECT_NE(std::string::npos, c.status().ToString().find("noise_scale"));
  }
}

TEST_F(GpmRtc, RefusesMalformedGuidance) {
  auto refused = [&](const InferenceOptions& io, const std::string& what) {
    Expected<PolicyChunk> c = policy_->Predict(obs_, io);
    ASSERT_FALSE(c.ok()) << what;
    EXPECT_NE(std::string::npos, c.status().ToString().find(what)) << c.status().ToString();
  };
  InferenceOptions io;
  io.rtc.weight.assign(31, 1.0f);
  io.rtc.target.assign(31 * 16, 0.3f);
  refused(io, "31 rows");
  io.rtc.weight.assign(2, 1.5f);
  io.rtc.target.assign(2 * 16, 0.3f);
  refused(io, "[0, 1]");
  io.rtc.weight.assign(2, 1.0f);
  io.rtc.target.assign(2 * 15, 0.3f);
  refused(io, "30 values for 2 rows of 16");
  io.rtc.target.assign(2 * 16, std::nanf(""));
  refused(io, "non-finite rtc.target");
  io.rtc.target.assign(2 * 16, 0.3f);
  io.rtc.max_guidance = 0.0f;
  refused(io, "max_guidance");
}

// A policy whose checkpoint crops the head camera: it reads the crop of whatever frame
// the robot sends, the same pixels a policy without crop reads when the robot sends the
// crop itself; the wrist cameras are read whole.
class GpmHeadCrop : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = TempDir("crop"); }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  std::unique_ptr<GpmPolicy> Save(const FrameCrop& crop, const std::string& name) {
    GpmOptions o = Tiny(Variant::kLara, Phase::kPost);
    o.head_crop = crop;
    o.world_model.head_crop = crop;
    o.keypoints = 4;
    nn::ParameterArena arena(6);  // one seed: both policies hold the same parameters
    GpmModel model(arena, o);
    std::vector<float> mean(kActionDim, 0.3f), std_(kActionDim, 0.2f);
    model.SetActionStatistics(EmbodimentIndex("agibot_g1"), mean.data(), std_.data());
    const std::string path = dir_ + "/" + name + ".ckpt";
    EXPECT_TRUE(nn::SaveCheckpoint(path, o.ConfigString(), arena, {}).ok());
    Expected<std::unique_ptr<GpmPolicy>> p = GpmPolicy::Load(path);
    EXPECT_TRUE(p.ok()) << p.status().ToString();
    return p.ok() ? std::move(*p) : nullptr;
  }

  static PolicyImage Frame(const char* cam, int size) {
    PolicyImage im{cam, size, size, std::vector<uint8_t>(static_cast<size_t>(size * size * 3))};
    // Each camera gets its own pattern, seeded by its name.
    const size_t seed = std::hash<std::string_view>{}(cam);
    for (size_t i = 0; i < im.rgb.size(); ++i)
      im.rgb[i] = static_cast<uint8_t>((i * 29 + i / 5 + seed) % 256);
    return im;
  }

  static PolicyObservation Observation(PolicyImage head) {
    PolicyObservation obs;
    obs.embodiment = "agibot_g1";
    obs.instruction = "place the eraser on the shelf";
    obs.state.assign(16, 0.1f);
    obs.images = {std::move(head), Frame("hand_left", 16), Frame("hand_right", 16)};
    return obs;
  }

  std::string dir_;
};

TEST_F(GpmHeadCrop, TheCheckpointsCropIsWhatTheHeadCameraGivesThePolicy) {
  const FrameCrop crop{0.25f, 0.5f, 0.75f, 1.0f};
  std::unique_ptr<GpmPolicy> cropped = Save(crop, "cropped");
  std::unique_ptr<GpmPolicy> whole = Save(FrameCrop{}, "whole");
  ASSERT_TRUE(cropped && whole);
  EXPECT_EQ(cropped->info().head_crop, crop);
  EXPECT_TRUE(whole->info().head_crop.IsWhole());
  // A 32 px head frame; its crop is the 16 x 16 box at columns 8..23, rows 16..31, which
  // the model (image_size 16) reads pixel for pixel.
  const PolicyImage head = Frame("head", 32);
  PolicyImage box{"head", 16, 16, std::vector<uint8_t>(16 * 16 * 3)};
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x)
      for (int c = 0; c < 3; ++c)
        box.rgb[static_cast<size_t>((y * 16 + x) * 3 + c)] =
            head.rgb[static_cast<size_t>(((y + 16) * 32 + x + 8) * 3 + c)];
  const InferenceOptions io{.flow_steps = 4, .seed = 3};
  Expected<PolicyChunk> a = cropped->Predict(Observation(head), io);
  Expected<PolicyChunk> b = whole->Predict(Observation(box), io);
  Expected<PolicyChunk> c = whole->Predict(Observation(head), io);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok()) << a.status().ToString();
  EXPECT_LT(MaxDiff(a->native, b->native), 1e-4f);
  // Without the crop the same frame is another image: the chunk differs.
  EXPECT_GT(MaxDiff(a->native, c->native), 1e-3f);
}

TEST_F(GpmHeadCrop, TheCropTravelsInTheConfigAndMustMatchTheWorldModel) {
  GpmOptions o = Tiny(Variant::kLara, Phase::kPost);
  o.head_crop = o.world_model.head_crop = FrameCrop{0.1f, 0.2f, 0.9f, 0.8f};
  ASSERT_TRUE(o.Validate().ok()) << o.Validate().ToString();
  Expected<GpmOptions> back = GpmOptions::FromConfigString(o.ConfigString());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->head_crop, o.head_crop);
  EXPECT_EQ(back->world_model.head_crop, o.head_crop);
  // Uncropped configs are written as they were before the option existed.
  GpmOptions plain = Tiny(Variant::kLara, Phase::kPost);
  EXPECT_EQ(plain.ConfigString().find("head_crop"), std::string::npos);
  o.world_model.head_crop = FrameCrop{};
  const Status s = o.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("differs from the world model"), std::string::npos) << s.ToString();
}

}  // namespace
}  // namespace wla3::models::gpm
