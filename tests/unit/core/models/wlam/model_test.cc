#include "wla3/models/wlam/wlam.h"

#include <cmath>

#include <gtest/gtest.h>

#include "wla3/models/wlam/dropout.h"
#include "wla3/models/wlam/flow.h"
#include "wla3/models/wlam/losses.h"
#include "wla3/nn/optimizer.h"
#include "wla3/tensor/rng.h"

namespace wla3::models::wlam {
namespace {

WlamOptions TestOptions() {
  WlamOptions o;
  o.image_size = 16;
  o.patch = 8;
  o.dim = 32;
  o.num_heads = 2;
  o.encoder_layers = 1;
  o.decoder_layers = 1;
  o.mlp_ratio = 2;
  return o;
}

// Four transitions of three families: 0 and 3 g1 (every camera, depth, state dims
// 0..21), 1 human (head only), 2 UMI (right wrist camera, state dims 22..29).
TransitionBatch SyntheticBatch(const WlamOptions& o, uint64_t seed) {
  TransitionBatch b(o, 4);
  tensor::Rng rng(seed);
  const int64_t hw = o.image_size * o.image_size;
  auto recorded = [](int i, int s) {
    if (i == 0 || i == 3) return true;
    if (i == 1) return s == 0;
    return s == 2;
  };
  for (int s = 0; s < kNumCameraSlots; ++s) {
    for (int64_t i = 0; i < b.n; ++i) {
      if (!recorded(static_cast<int>(i), s)) continue;
      b.camera_recorded[s][i] = 1;
      b.flow_recorded[s][i] = 1;
      b.depth_recorded[s][i] = (i == 0 || i == 3) ? 1.0f : 0.0f;
      for (int64_t k = 0; k < 3 * hw; ++k) {
        const float x = rng.Uniform();
        b.image0[s][i * 3 * hw + k] = x;
        b.image1[s][i * 3 * hw + k] =
            std::fmin(1.0f, std::fmax(0.0f, x + 0.2f * (rng.Uniform() - 0.5f)));
      }
      for (int64_t k = 0; k < 2 * hw; ++k) b.flow[s][i * 2 * hw + k] = rng.Normal();
      const int64_t cells = o.patches_per_camera() * 2;
      for (int64_t k = 0; k < cells; ++k) b.flow_patch[s][i * cells + k] = rng.Normal();
      for (int64_t k = 0; k < hw; ++k) b.depth1[s][i * hw + k] = 0.5f + rng.Uniform();
    }
  }
  b.profile = {0, 1, 2, 0};
  for (int64_t i : {0, 2, 3}) {
    b.state_recorded[i] = 1;
    const int begin = i == 2 ? 22 : 0, end = i == 2 ? 30 : 22;
    for (int j = begin; j < end; ++j) {
      b.state_dims[i * kStateDim + j] = 1;
      b.state0[i * kStateDim + j] = rng.Normal();
      const float change = rng.Normal();
      b.state1[i * kStateDim + j] = b.state0[i * kStateDim + j] + 0.3f * change;
      b.state_change[i * kStateDim + j] = change;  // change std 0.3 in state units
    }
  }
  for (float& e : b.noise) e = rng.Normal();
  b.InputAllRecorded(o);
  return b;
}

std::vector<float> G(const WlamModel& m, const TransitionBatch& b) {
  tensor::NoGradGuard ng;
  return m.Encode(b).g.ToVector();
}

// Largest absolute difference. Equal computations on buffers of different alignment
// may differ in the last bit (SIMD paths), so "unchanged" means below 1e-5 here.
float MaxDiff(const std::vector<float>& a, const std::vector<float>& b) {
  EXPECT_EQ(a.size(), b.size());
  float m = 0;
  for (size_t i = 0; i < a.size() && i < b.size(); ++i) m = std::fmax(m, std::fabs(a[i] - b[i]));
  return m;
}

std::vector<float> Row(const std::vector<float>& v, int64_t i, int64_t width) {
  return std::vector<float>(v.begin() + i * width, v.begin() + (i + 1) * width);
}

TEST(WlamModel, OutputShapesAndDeterminism) {
  WlamOptions o = TestOptions();
  nn::ParameterArena arena(5);
  WlamModel m(arena, o);
  TransitionBatch b = SyntheticBatch(o, 1);
  tensor::NoGradGuard ng;
  EncoderOutput e = m.Encode(b);
  EXPECT_EQ(e.g.shape(), (tensor::Shape{4, 32}));
  EXPECT_EQ(e.mu.shape(), (tensor::Shape{4, kLatentDim}));
  EXPECT_EQ(e.log_sigma.shape(), (tensor::Shape{4, kLatentDim}));
  // Two passes in one process can differ in the last bits when the threaded kernels
  // run (seen: up to 5e-7 in some of these 128 values, only with more than one OpenMP
  // thread), so reproducibility is asserted to 1e-5. Bitwise identity across ranks
  // rests on the reduced gradient, not on the forward pass.
  EXPECT_LT(MaxDiff(m.Encode(b).g.ToVector(), e.g.ToVector()), 1e-5f);
  DecoderOutput d = m.Decode(b, e.mu);
  for (int s = 0; s < kNumCameraSlots; ++s) {
    EXPECT_EQ(d.pixels[s].shape(), (tensor::Shape{4, 4, 3 * 64}));
    EXPECT_EQ(d.flow[s].shape(), (tensor::Shape{4, 4, 2 * 64}));
    EXPECT_EQ(d.depth[s].shape(), (tensor::Shape{4, 4, 64}));
  }
  EXPECT_EQ(d.state.shape(), (tensor::Shape{4, kStateDim}));
  nn::ParameterArena arena2(5);
  WlamModel m2(arena2, o);
  EXPECT_LT(MaxDiff(G(m2, b), e.g.ToVector()), 1e-5f);  // initialisation is a function of the seed
}

// The change statistics have one row of 32 per offset. A config that names no offsets
// (every checkpoint written before offsets were sampled) has the one row those had,
// under the same name and size, so it still loads.
TEST(WlamModel, KeepsOneRowOfChangeStatisticsPerOffsetAndAnOldConfigHasOne) {
  WlamOptions o = TestOptions();
  Expected<WlamOptions> old = WlamOptions::FromConfigString(o.ConfigString());
  ASSERT_TRUE(old.ok()) << old.status().ToString();
  EXPECT_EQ(o.ConfigString().find("max_offset"), std::string::npos);
  EXPECT_EQ(old->max_offset, 1);
  nn::ParameterArena one_arena(1);
  WlamModel one(one_arena, *old);
  EXPECT_EQ(one_arena.info(one_arena.Find("wlam.norm.state_change_std")).size, size_t{kStateDim});
  o.max_offset = 3;
  Expected<WlamOptions> back = WlamOptions::FromConfigString(o.ConfigString());
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->max_offset, 3);
  nn::ParameterArena arena(1);
  WlamModel m(arena, *back);
  EXPECT_EQ(arena.info(arena.Find("wlam.norm.state_change_std")).size, size_t{3 * kStateDim});
  std::vector<float> row(kStateDim);
  for (int h = 1; h <= 3; ++h) {
    for (int j = 0; j < kStateDim; ++j) row[j] = 0.1f * h + 0.001f * j;
    m.SetStateChangeStatistics(h, row.data());
  }
  for (int h = 1; h <= 3; ++h)
    for (int j = 0; j < kStateDim; ++j)
      EXPECT_FLOAT_EQ(m.state_change_std(h)[j], 0.1f * h + 0.001f * j) << h << " " << j;
  o.max_offset = 0;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(WlamModel, ADroppedStreamAtBothEndpointsNeverReachesTheEncoder) {
  WlamOptions o = TestOptions();
  nn::ParameterArena arena(7);
  WlamModel m(arena, o);
  TransitionBatch b = SyntheticBatch(o, 2);
  StreamMask drop_wrist;
  drop_wrist.camera = {true, false, true};
  drop_wrist.state = true;
  ApplyStreamMask(drop_wrist, 0, &b);
  const std::vector<float> before = G(m, b);
  TransitionBatch changed = b;
  const int64_t frame = 3 * o.image_size * o.image_size;
  for (int64_t k = 0; k < frame; ++k) {
    changed.image0[1][k] = 1.0f - changed.image0[1][k];
    changed.image1[1][k] = 0.5f;
  }
  EXPECT_LT(MaxDiff(Row(G(m, changed), 0, o.dim), Row(before, 0, o.dim)), 1e-5f);
  // The state stream dropped: its values at t and t+h are not read.
  StreamMask drop_state = drop_wrist;
  drop_state.camera[1] = true;
  drop_state.state = false;
  ApplyStreamMask(drop_state, 0, &b);
  ApplyStreamMask(drop_state, 0, &changed);
  const std::vector<float> with_wrist = G(m, b);
  EXPECT_GT(MaxDiff(Row(G(m, changed), 0, o.dim), Row(with_wrist, 0, o.dim)),
            1e-3f);  // now it is seen
  TransitionBatch state_changed = b;
  for (int j = 0; j < kStateDim; ++j) {
    state_changed.state0[j] += 1.0f;
    state_changed.state1[j] -= 1.0f;
  }
  EXPECT_LT(MaxDiff(Row(G(m, state_changed), 0, o.dim), Row(with_wrist, 0, o.dim)), 1e-5f);
}

// Paper Table 5's input variants: which of a fully recorded g1 transition's streams
// reach the encoder. A stream reaches it when changing that stream (at both endpoints)
// changes g; a stream the variant does not use must leave g exactly as it was.
TEST(WlamModel, EachInputVariantEncodesExactlyTheStreamsItNames) {
  struct Expect {
    InputVariant inputs;
    bool head, wrists, state;
  };
  for (const Expect& x : {Expect{InputVariant::kPrimary, true, false, false},
                          Expect{InputVariant::kCameras, true, true, false},
                          Expect{InputVariant::kFull, true, true, true}}) {
    WlamOptions o = TestOptions();
    o.inputs = x.inputs;
    nn::ParameterArena arena(11);
    WlamModel m(arena, o);
    const TransitionBatch b = SyntheticBatch(o, 4);  // InputAllRecorded for the variant
    const std::vector<float> base = Row(G(m, b), 0, o.dim);  // sample 0: g1, all recorded
    const int64_t frame = 3 * o.image_size * o.image_size;
    auto moved = [&](const TransitionBatch& c) { return MaxDiff(Row(G(m, c), 0, o.dim), base); };
    auto expect = [&](bool seen, float diff, const char* stream) {
      if (seen) {
        EXPECT_GT(diff, 1e-3f) << InputVariantName(x.inputs) << ": " << stream << " not seen";
      } else {
        EXPECT_LT(diff, 1e-5f) << InputVariantName(x.inputs) << ": " << stream << " reached g";
      }
    };
    TransitionBatch head = b;
    for (int64_t k = 0; k < frame; ++k) {
      head.image0[0][k] = 1.0f - head.image0[0][k];
      head.image1[0][k] = 0.5f;
    }
    expect(x.head, moved(head), "the head camera");
    TransitionBatch wrists = b;
    for (int s = 1; s < kNumCameraSlots; ++s)
      for (int64_t k = 0; k < frame; ++k) {
        wrists.image0[s][k] = 1.0f - wrists.image0[s][k];
        wrists.image1[s][k] = 0.5f;
      }
    expect(x.wrists, moved(wrists), "the wrist cameras");
    TransitionBatch state = b;
    for (int j = 0; j < kStateDim; ++j) {
      state.state0[j] += 1.0f;
      state.state1[j] -= 1.0f;
      state.state_change[j] -= 2.0f;
    }
    expect(x.state, moved(state), "the state");
  }
}

TEST(WlamModel, AbsentModalitiesAreNeverInTheLossAndPresentOnesAre) {
  WlamOptions o = TestOptions();
  nn::ParameterArena arena(9);
  WlamModel m(arena, o);
  TransitionBatch b = SyntheticBatch(o, 3);
  tensor::NoGradGuard ng;
  // The decoding is computed once, so that only the targets differ between calls.
  const DecoderOutput d = m.Decode(b, m.Encode(b).mu);
  auto losses = [&](const TransitionBatch& x) {
    std::array<LossTerm, kNumReconstruction> t = ReconstructionLosses(o, x, d);
    std::array<double, kNumReconstruction> v{};
    for (int k = 0; k < kNumReconstruction; ++k)
      v[k] = t[k].count > 0 ? t[k].numerator.item() : 0.0;
    return v;
  };
  const auto base = losses(b);
  // The human sample (1) has no wrist cameras, no depth and no state: garbage there
  // changes nothing.
  TransitionBatch garbage = b;
  const int64_t hw = o.image_size * o.image_size;
  for (int s : {1, 2})
    for (int64_t k = 0; k < 3 * hw; ++k) garbage.image1[s][1 * 3 * hw + k] = 9.0f;
  for (int64_t k = 0; k < hw; ++k) garbage.depth1[0][1 * hw + k] = 9.0f;
  for (int j = 0; j < kStateDim; ++j) garbage.state1[1 * kStateDim + j] = 9.0f;
  for (int j = 0; j < kStateDim; ++j) garbage.state_change[1 * kStateDim + j] = 9.0f;
  const int64_t cells = o.patches_per_camera() * 2;
  for (int s : {1, 2})
    for (int64_t k = 0; k < cells; ++k) garbage.flow_patch[s][1 * cells + k] = 9.0f;
  EXPECT_EQ(losses(garbage), base);
  // A camera whose flow target is not recorded (flow_h != h) is not in either flow term.
  TransitionBatch no_flow = b;
  no_flow.flow_recorded[0][1] = 0.0f;
  for (int64_t k = 0; k < cells; ++k) no_flow.flow_patch[0][1 * cells + k] = 9.0f;
  for (int64_t k = 0; k < 2 * hw; ++k) no_flow.flow[0][1 * 2 * hw + k] = 9.0f;
  EXPECT_LT(losses(no_flow)[kFlowPatch], base[kFlowPatch]);
  EXPECT_LT(losses(no_flow)[kFlow], base[kFlow]);
  // Padding dims of a recorded state are not in the loss either.
  TransitionBatch padding = b;
  padding.state_change[0 * kStateDim + 25] = 9.0f;
  EXPECT_EQ(losses(padding)[kState], base[kState]);
  // Recorded targets are.
  TransitionBatch present = b;
  present.image1[0][1 * 3 * hw] += 1.0f;
  present.state_change[2 * kStateDim + 23] += 1.0f;
  present.flow_patch[0][1 * cells] += 1.0f;
  EXPECT_NE(losses(present)[kPixel], base[kPixel]);
  EXPECT_NE(losses(present)[kState], base[kState]);
  EXPECT_NE(losses(present)[kFlowPatch], base[kFlowPatch]);
  std::array<LossTerm, kNumReconstruction> t = ReconstructionLosses(o, b, d);
  const double patch_values = 4.0 * 3 * 64;  // patches x channels x pixels per camera
  // head: samples 0, 1, 3; hand_left: 0, 3; hand_right: 0, 2, 3.
  EXPECT_DOUBLE_EQ(t[kPixel].count, 8 * patch_values);
  EXPECT_DOUBLE_EQ(t[kDepth].count, 2.0 * 3 * 4 * 64);  // two g1 samples x 3 cameras
  EXPECT_DOUBLE_EQ(t[kState].count, 2.0 * 22 + 8);
  EXPECT_DOUBLE_EQ(t[kFlowPatch].count, 8 * 4.0 * 2);  // recorded cameras x patches x 2
}

TEST(WlamModel, PatchFlowTermEqualsTheHandComputedSumOverRecordedCameras) {
  WlamOptions o = TestOptions();
  nn::ParameterArena arena(12);
  WlamModel m(arena, o);
  TransitionBatch b = SyntheticBatch(o, 4);
  b.flow_recorded[2][3] = 0.0f;  // g1 sample 3: no flow target on its right wrist
  tensor::NoGradGuard ng;
  DecoderOutput d = m.Decode(b, m.Encode(b).mu);
  const double value = ReconstructionLosses(o, b, d)[kFlowPatch].numerator.item();
  const int64_t cells = o.patches_per_camera() * 2;
  double sum = 0;
  for (int s = 0; s < kNumCameraSlots; ++s) {
    ASSERT_TRUE(d.flow_patch[s].defined());
    EXPECT_EQ(d.flow_patch[s].shape(), (tensor::Shape{b.n, o.patches_per_camera(), 2}));
    std::vector<float> pred = d.flow_patch[s].ToVector();
    for (int64_t i = 0; i < b.n; ++i) {
      if (b.flow_recorded[s][i] == 0) continue;
      for (int64_t k = 0; k < cells; ++k) {
        const double e = pred[i * cells + k] - b.flow_patch[s][i * cells + k];
        sum += e * e;
      }
    }
  }
  EXPECT_NEAR(value, sum, 1e-4 * sum);
}

// The change token's input: the amplified frame change and its magnitude, averaged
// over 4 px cells.
TEST(WlamModel, PooledFrameChangeIsTheCellMeanOfTheAmplifiedChangeAndItsMagnitude) {
  const int64_t n = 2, hw = 8;  // 2 x 2 cells per plane
  std::vector<float> x0(static_cast<size_t>(n * 3 * hw * hw), 0.5f), x1 = x0;
  x1[(1 * 3 + 2) * hw * hw + 5 * hw + 6] += 0.16f;  // sample 1, blue, pixel (y 5, x 6)
  x1[0] -= 0.32f;                                   // sample 0, red, pixel (0, 0)
  x1[1] += 0.32f;                                   // and its neighbour (0, 1)
  const std::vector<float> p = PooledFrameChange(x0, x1, n, hw);
  ASSERT_EQ(p.size(), static_cast<size_t>(n * 6 * 4));
  const float g = kFrameChangeGain / 16;
  for (size_t k = 0; k < p.size(); ++k) {
    float expected = 0.0f;                           // [sample][6 channels][2 x 2]
    if (k == 3 * 4) expected = 0.64f * g;            // sample 0 red |d|: the signed sum cancels
    if (k == (6 + 2) * 4 + 3) expected = 0.16f * g;  // sample 1 blue d, cell (1, 1)
    if (k == (6 + 5) * 4 + 3) expected = 0.16f * g;  // and its |d|
    EXPECT_NEAR(p[k], expected, 1e-6f) << k;
  }
  WlamOptions bad = TestOptions();
  bad.image_size = 18, bad.patch = 2;  // 18 % 4 != 0
  EXPECT_FALSE(bad.Validate().ok());
}

TEST(WlamModel, PixelTermEqualsTheHandComputedSumOverRecordedCameras) {
  WlamOptions o = TestOptions();
  nn::ParameterArena arena(11);
  WlamModel m(arena, o);
  TransitionBatch b = SyntheticBatch(o, 4);
  tensor::NoGradGuard ng;
  DecoderOutput d = m.Decode(b, m.Encode(b).mu);
  std::array<LossTerm, kNumReconstruction> t = ReconstructionLosses(o, b, d);
  const int64_t hw = o.image_size, p = o.patch, grid = hw / p;
  double sum = 0, count = 0;
  for (int s = 0; s < kNumCameraSlots; ++s) {
    std::vector<float> pred = d.pixels[s].ToVector();
    for (int64_t i = 0; i < b.n; ++i) {
      if (b.camera_recorded[s][i] == 0) continue;
      for (int64_t py = 0; py < grid; ++py)
        for (int64_t px = 0; px < grid; ++px)
          for (int64_t c = 0; c < 3; ++c)
            for (int64_t dy = 0; dy < p; ++dy)
              for (int64_t dx = 0; dx < p; ++dx) {
                const float target =
                    b.image1[s][((i * 3 + c) * hw + py * p + dy) * hw + px * p + dx];
                const float y =
                    pred[((i * grid * grid + py * grid + px) * 3 + c) * p * p + dy * p + dx];
                sum += double(y - target) * (y - target);
                count += 1;
              }
    }
  }
  EXPECT_NEAR(t[kPixel].numerator.item(), sum, 1e-3 * sum);
  EXPECT_DOUBLE_EQ(t[kPixel].count, count);
}

TEST(WlamModel, TrainingOnAFixedBatchLowersEveryTerm) {
  WlamOptions o = TestOptions();
  nn::ParameterArena arena(13);
  WlamModel m(arena, o);
  TransitionBatch b = SyntheticBatch(o, 5), shifted = SyntheticBatch(o, 6);
  nn::AdamWOptions ao;
  ao.weight_decay = 0.0f;
  nn::AdamW opt(arena, ao);
  std::array<float, kNumBranches> first{}, last{};
  const float weights[kNumBranches] = {1, 1, 1, 1, 1, 0.05f, 1};
  for (int step = 0; step < 30; ++step) {
    arena.ZeroGrad();
    tensor::Tape tape;
    EncoderOutput e = m.Encode(b), e2 = m.Encode(shifted);
    DecoderOutput d = m.Decode(b, tensor::Reparameterize(e.mu, e.Logvar(), b.NoiseTensor()));
    std::array<LossTerm, kNumReconstruction> rec = ReconstructionLosses(o, b, d);
    std::array<LossTerm, kNumBranches> terms = {rec[0],
                                                rec[1],
                                                rec[2],
                                                rec[3],
                                                rec[4],
                                                KlTerm(e.mu, e.Logvar(), {1, 1, 1, 1}),
                                                OverlapTerm(e.mu, e2.mu, {1, 1, 1, 1})};
    Tensor total;
    for (int k = 0; k < kNumBranches; ++k) {
      (step == 0 ? first : last)[k] = terms[k].Value();
      Tensor part = tensor::Scale(terms[k].numerator, weights[k] / float(terms[k].count));
      total = total.defined() ? tensor::Add(total, part) : part;
    }
    tape.Backward(total);
    ASSERT_TRUE(opt.Step(5e-3f).applied);
  }
  for (int k = 0; k < kNumBranches; ++k)
    EXPECT_LT(last[k], first[k]) << BranchName(k) << " from " << first[k] << " to " << last[k];
}

TEST(WlamFlow, DisRecoversATranslation) {
  const int w = 32, h = 32;
  std::vector<uint8_t> a(w * h * 3), b(w * h * 3);
  auto pattern = [](float x, float y) {
    return static_cast<uint8_t>(127 + 60 * std::sin(0.5f * x) + 60 * std::cos(0.4f * y));
  };
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        a[(y * w + x) * 3 + c] = pattern(float(x), float(y));
        b[(y * w + x) * 3 + c] = pattern(float(x) - 2.0f, float(y) - 1.0f);  // moved (+2, +1)
      }
  std::vector<float> f = DisFlow(a.data(), b.data(), w, h);
  double dx = 0, dy = 0;
  int count = 0;
  for (int y = 8; y < 24; ++y)
    for (int x = 8; x < 24; ++x, ++count) {
      dx += f[(y * w + x) * 2];
      dy += f[(y * w + x) * 2 + 1];
    }
  EXPECT_NEAR(dx / count, 2.0, 0.5);
  EXPECT_NEAR(dy / count, 1.0, 0.5);
}

}  // namespace
}  // namespace wla3::models::wlam
