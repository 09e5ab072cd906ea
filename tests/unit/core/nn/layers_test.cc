// Layers: shapes, parameter names, and gradients (input and every parameter) against
// central finite differences.
#include "wla3/nn/layers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "wla3/nn/attention.h"
#include "wla3/nn/conv.h"
#include "wla3/nn/embedding.h"
#include "wla3/tensor/rng.h"

namespace wla3::nn {
namespace {

using tensor::Rng;
using tensor::Tape;

Tensor Random(const Shape& s, uint64_t seed, bool grad = true) {
  Rng rng(seed);
  Tensor t = tensor::RandomNormal(s, rng);
  t.set_requires_grad(grad);
  return t;
}

// Checks d/dx and d/d(arena) of L = sum(w * f(x)); returns the number of mismatches.
int CheckLayerGradients(ParameterArena& arena, const std::function<Tensor(const Tensor&)>& f,
                        Tensor x, double eps = 5e-3, double atol = 2e-3, double rtol = 3e-2) {
  std::vector<float> w;
  {
    tensor::NoGradGuard ng;
    Tensor probe = f(x);
    Rng rng(99);
    for (int64_t i = 0; i < probe.numel(); ++i) w.push_back(2 * rng.Uniform() - 1);
  }
  auto loss = [&]() {
    tensor::NoGradGuard ng;
    Tensor out = f(x);
    double acc = 0;
    for (int64_t i = 0; i < out.numel(); ++i) acc += double(out.data()[i]) * w[size_t(i)];
    return acc;
  };
  arena.ZeroGrad();
  {
    Tape tape;
    tape.Backward(f(x), w);
  }
  int failures = 0;
  auto check = [&](float* p, double analytic, const std::string& what) {
    const float saved = *p;
    *p = float(saved + eps);
    const double plus = loss();
    *p = float(saved - eps);
    const double minus = loss();
    *p = saved;
    const double numeric = (plus - minus) / (2 * eps);
    if (std::fabs(numeric - analytic) >
        atol + rtol * std::max(std::fabs(numeric), std::fabs(analytic))) {
      if (++failures <= 10) {
        ADD_FAILURE() << what << ": analytic " << analytic << " vs numeric " << numeric;
      }
    }
  };
  const std::vector<float> gx = x.GradToVector();
  for (int64_t i = 0; i < x.numel(); ++i)
    check(x.data() + i, gx[size_t(i)], "input " + std::to_string(i));
  for (const ParamInfo& p : arena.params()) {
    if (p.frozen) continue;
    // At most 24 elements per parameter keep the test fast; strided to cover the tensor.
    const size_t stride = std::max<size_t>(1, p.size / 24);
    for (size_t i = 0; i < p.size; i += stride) {
      check(arena.data() + p.offset + i, arena.grads()[p.offset + i],
            p.name + "[" + std::to_string(i) + "]");
    }
  }
  return failures;
}

TEST(Layers, LinearMatchesFormulaAndGradients) {
  ParameterArena arena(1);
  Linear fc(arena, "fc", 4, 3);
  EXPECT_EQ(fc.weight().shape(), (Shape{3, 4}));
  const float bound = 0.5f;
  for (float v : fc.weight().ToVector()) EXPECT_LE(std::fabs(v), bound);
  EXPECT_EQ(0, CheckLayerGradients(
                   arena, [&](const Tensor& x) { return fc.Forward(x); }, Random({2, 3, 4}, 1)));
}

TEST(Layers, LayerNormAndMlpGradients) {
  ParameterArena arena(2);
  LayerNorm ln(arena, "ln", 6);
  Mlp mlp(arena, "mlp", {6, 12, 5, Activation::kGelu});
  Mlp mlp_silu(arena, "mlp2", {5, 7, 0, Activation::kSilu});
  EXPECT_EQ(
      0, CheckLayerGradients(
             arena, [&](const Tensor& x) { return mlp_silu.Forward(mlp.Forward(ln.Forward(x))); },
             Random({3, 6}, 2)));
}

TEST(Layers, TransformerBlockGradientsWithMask) {
  ParameterArena arena(3);
  TransformerBlock block(arena, "blk", {8, 2, 2, Activation::kGelu, 1e-5f});
  EXPECT_GE(arena.Find("blk.attn.qkv.weight"), 0);
  EXPECT_GE(arena.Find("blk.mlp.fc2.bias"), 0);
  Tensor keep = Tensor::FromVector({2, 1, 3}, {1, 1, 0, 1, 1, 1});
  EXPECT_EQ(0, CheckLayerGradients(
                   arena,
                   [&](const Tensor& x) {
                     return block.Forward(x, {keep, false});
                   },
                   Random({2, 3, 8}, 3)));
}

TEST(Layers, PerceiverBlockGradients) {
  ParameterArena arena(4);
  PerceiverBlock block(arena, "p", {8, 6, 2, 2, 1, 3, 1e-5f});
  Tensor context = Random({2, 5, 6}, 5);
  Tensor keep = Tensor::FromVector({2, 1, 5}, {1, 1, 1, 1, 0, 1, 1, 0, 0, 1});
  Tensor latents = block.InitialLatents(2);
  EXPECT_EQ(latents.shape(), (Shape{2, 3, 8}));
  // Latents start at N(0, 0.02): at that scale their layer norm is too curved for a
  // finite-difference step, so give them unit scale first.
  const ParamInfo& lat = arena.info(arena.Find("p.latents"));
  tensor::Rng rng(11);
  for (size_t i = 0; i < lat.size; ++i) arena.data()[lat.offset + i] = rng.Normal();
  // Through the context (and all parameters, learned latents included).
  EXPECT_EQ(0, CheckLayerGradients(
                   arena,
                   [&](const Tensor& c) {
                     return block.Forward(block.InitialLatents(2), c, {keep, false});
                   },
                   context));
}

TEST(Layers, PatchEmbedEqualsConvolutionAndHasGradients) {
  ParameterArena arena(5);
  PatchEmbed pe(arena, "pe", {2, 4, 4, 2, 3, true});
  EXPECT_EQ(pe.num_patches(), 4);
  Tensor img = Random({1, 2, 4, 4}, 6);
  Tensor out = pe.Forward(img);
  EXPECT_EQ(out.shape(), (Shape{1, 4, 3}));
  // Patch 1 (top-right), output channel 2, computed as a convolution by hand.
  const float* w = arena.data() + arena.info(arena.Find("pe.proj.weight")).offset;
  const float* b = arena.data() + arena.info(arena.Find("pe.proj.bias")).offset;
  const float* pos = arena.data() + arena.info(arena.Find("pe.pos")).offset;
  double conv = b[2] + pos[1 * 3 + 2];
  for (int c = 0; c < 2; ++c)
    for (int dy = 0; dy < 2; ++dy)
      for (int dx = 0; dx < 2; ++dx)
        conv += double(w[2 * 8 + c * 4 + dy * 2 + dx]) * img.data()[c * 16 + dy * 4 + 2 + dx];
  EXPECT_NEAR(out.data()[1 * 3 + 2], conv, 1e-5);
  EXPECT_EQ(0, CheckLayerGradients(
                   arena, [&](const Tensor& x) { return pe.Forward(x); }, img));
}

TEST(Layers, Conv2dEqualsDirectConvolutionAndHasGradients) {
  ParameterArena arena(11);
  Conv2d conv(arena, "c", {.in = 2, .out = 3, .kernel = 3, .stride = 2, .pad = 1});
  Tensor x = Random({1, 5, 4, 2}, 12);  // [B, H, W, C]
  Tensor y = conv.Forward(x);
  EXPECT_EQ(y.shape(), (Shape{1, 3, 2, 3}));
  // Output (1, 1), channel 2: the window centred on input (2, 2), computed by hand.
  const float* w = arena.data() + arena.info(arena.Find("c.weight")).offset;
  const float* b = arena.data() + arena.info(arena.Find("c.bias")).offset;
  double direct = b[2];
  for (int dy = 0; dy < 3; ++dy)
    for (int dx = 0; dx < 3; ++dx)
      for (int c = 0; c < 2; ++c) {
        const int iy = 2 - 1 + dy, ix = 2 - 1 + dx;
        direct += double(w[2 * 18 + (dy * 3 + dx) * 2 + c]) * x.data()[(iy * 4 + ix) * 2 + c];
      }
  EXPECT_NEAR(y.data()[(1 * 2 + 1) * 3 + 2], direct, 1e-5);
  EXPECT_EQ(0, CheckLayerGradients(
                   arena, [&](const Tensor& in) { return conv.Forward(in); }, x));
}

TEST(Layers, SpatialSoftmaxFindsAPeakToSubPixelPrecision) {
  // One sharp peak at (x = 3, y = 1) of a 4 x 5 map, and a second keypoint split evenly
  // between two neighbouring pixels: its expectation lies half-way between them.
  std::vector<float> f(4 * 5 * 2, 0.0f);
  f[(1 * 5 + 3) * 2 + 0] = 40.0f;
  f[(2 * 5 + 0) * 2 + 1] = 40.0f;
  f[(2 * 5 + 1) * 2 + 1] = 40.0f;
  Tensor kp = SpatialSoftmax(Tensor::FromVector({1, 4, 5, 2}, f));
  ASSERT_EQ(kp.shape(), (Shape{1, 2, 2}));
  EXPECT_NEAR(kp.data()[0], -1.0f + 2.0f * 3 / 4, 1e-4);  // x of column 3 of 5
  EXPECT_NEAR(kp.data()[1], -1.0f + 2.0f * 1 / 3, 1e-4);  // y of row 1 of 4
  EXPECT_NEAR(kp.data()[2], -1.0f + 2.0f * 0.5f / 4, 1e-4);
  EXPECT_NEAR(kp.data()[3], -1.0f + 2.0f * 2 / 3, 1e-4);
  // A flat map: the centre.
  Tensor flat = SpatialSoftmax(Tensor::Zeros({1, 3, 3, 1}));
  EXPECT_NEAR(flat.data()[0], 0.0f, 1e-6);
  EXPECT_NEAR(flat.data()[1], 0.0f, 1e-6);
}

TEST(Layers, KeypointEncoderShapesAndGradients) {
  ParameterArena arena(13);
  KeypointEncoder enc(arena, "kp",
                      {.channels = 2, .height = 6, .width = 6, .widths = {3, 4}, .keypoints = 2});
  EXPECT_EQ(enc.keypoints(), 2);
  EXPECT_GE(arena.Find("kp.conv.0.weight"), 0);
  EXPECT_GE(arena.Find("kp.conv.1.weight"), 0);
  EXPECT_GE(arena.Find("kp.score.weight"), 0);
  Tensor img = Random({2, 2, 6, 6}, 14);
  Tensor kp = enc.Forward(img);
  EXPECT_EQ(kp.shape(), (Shape{2, 2, 2}));
  for (float v : kp.ToVector()) {
    EXPECT_GE(v, -1.0f);
    EXPECT_LE(v, 1.0f);
  }
  // eps below the smallest ReLU pre-activation, so that no difference straddles a kink.
  EXPECT_EQ(0, CheckLayerGradients(
                   arena, [&](const Tensor& x) { return enc.Forward(x); }, img, 1e-3));
}

// first_stride 2: the parameters of the stride-1 encoder of a frame half the size, and
// every pixel of the full frame still reaches the keypoints (3x3 windows at stride 2
// overlap).
TEST(Layers, KeypointEncoderWithAStridedFirstConvolutionReadsEveryPixel) {
  ParameterArena half_arena(13), strided_arena(13);
  KeypointEncoder half(half_arena, "kp",
                       {.channels = 2, .height = 6, .width = 6, .widths = {3, 4}, .keypoints = 2});
  KeypointEncoder strided(strided_arena, "kp",
                          {.channels = 2,
                           .height = 12,
                           .width = 12,
                           .widths = {3, 4},
                           .keypoints = 2,
                           .first_stride = 2});
  EXPECT_EQ(half_arena.LayoutString(), strided_arena.LayoutString());
  Tensor img = Random({1, 2, 12, 12}, 15);
  const std::vector<float> before = strided.Forward(img).ToVector();
  ASSERT_EQ(before.size(), 4u);
  for (int y : {0, 1, 6, 11}) {
    for (int x : {0, 3, 7, 11}) {
      Tensor moved = Tensor::FromVector({1, 2, 12, 12}, img.ToVector());
      moved.data()[y * 12 + x] += 5.0f;  // channel 0
      const std::vector<float> after = strided.Forward(moved).ToVector();
      double change = 0;
      for (size_t i = 0; i < after.size(); ++i) change += std::fabs(after[i] - before[i]);
      EXPECT_GT(change, 0.0) << "pixel (" << y << ", " << x << ") does not reach the keypoints";
    }
  }
  EXPECT_EQ(0, CheckLayerGradients(
                   strided_arena, [&](const Tensor& x) { return strided.Forward(x); }, img, 1e-3));
}

TEST(Layers, TimeEmbeddingFilmAndAdaNorm) {
  Tensor t = Tensor::FromVector({2}, {0.0f, 0.5f});
  Tensor e = SinusoidalTimeEmbedding(t, 8);
  EXPECT_EQ(e.shape(), (Shape{2, 8}));
  EXPECT_FLOAT_EQ(e.data()[0], 1.0f);  // cos(0)
  EXPECT_FLOAT_EQ(e.data()[4], 0.0f);  // sin(0)
  EXPECT_NEAR(e.data()[8 + 4], std::sin(500.0), 1e-5);
  ParameterArena arena(6);
  AdaLayerNorm ada(arena, "ada", 4, 8);
  Tensor x = Random({2, 3, 4}, 7);
  // Zero-initialised modulation: starts as a plain layer norm.
  Tensor y = ada.Forward(x, e);
  Tensor ln = tensor::LayerNorm(x, Tensor(), Tensor());
  for (int64_t i = 0; i < y.numel(); ++i) EXPECT_NEAR(y.data()[i], ln.data()[i], 1e-6);
  // Perturb the modulation so its gradients are not trivially at zero, then check.
  for (size_t i = 0; i < arena.size(); ++i) arena.data()[i] += 0.1f * float(i % 7) - 0.3f;
  EXPECT_EQ(0, CheckLayerGradients(
                   arena, [&](const Tensor& v) { return ada.Forward(v, e); }, x));
}

TEST(Layers, CrossAttentionLayerGradients) {
  ParameterArena arena(7);
  MultiHeadAttention attn(arena, "x", {8, 4, 6, true}, /*cross=*/true);
  Tensor ctx = Random({2, 5, 6}, 8, false);
  EXPECT_EQ(
      0, CheckLayerGradients(
             arena, [&](const Tensor& q) { return attn.Forward(q, ctx); }, Random({2, 3, 8}, 9)));
}

}  // namespace
}  // namespace wla3::nn
