#include "wla3/nn/optimizer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "wla3/nn/layers.h"

namespace wla3::nn {
namespace {

TEST(AdamW, MatchesHandComputedUpdates) {
  ParameterArena arena;
  const ParamId id = arena.Add("w", {2}, Init::Constant(1.0f));
  AdamW opt(arena, {0.9f, 0.999f, 1e-8f, 0.1f, 0.0f});
  const float lr = 0.01f;
  double p[2] = {1.0, 1.0}, m[2] = {0, 0}, v[2] = {0, 0};
  const double g_seq[3][2] = {{0.5, -2.0}, {0.1, 0.3}, {-1.0, 0.0}};
  for (int t = 1; t <= 3; ++t) {
    arena.grads()[0] = float(g_seq[t - 1][0]);
    arena.grads()[1] = float(g_seq[t - 1][1]);
    StepResult r = opt.Step(lr);
    ASSERT_TRUE(r.applied);
    for (int i = 0; i < 2; ++i) {
      const double g = g_seq[t - 1][i];
      p[i] *= 1.0 - lr * 0.1;
      m[i] = 0.9 * m[i] + 0.1 * g;
      v[i] = 0.999 * v[i] + 0.001 * g * g;
      const double mh = m[i] / (1 - std::pow(0.9, t)), vh = v[i] / (1 - std::pow(0.999, t));
      p[i] -= lr * mh / (std::sqrt(vh) + 1e-8);
      EXPECT_NEAR(arena.View(id).data()[i], p[i], 1e-6) << "step " << t << " elem " << i;
    }
  }
  EXPECT_EQ(opt.step(), 3);
}

TEST(AdamW, NonFiniteGradientSkipsTheWholeStep) {
  ParameterArena arena;
  arena.Add("a", {3}, Init::Constant(2.0f));
  arena.Add("b", {3}, Init::Constant(3.0f));
  AdamW opt(arena, {});
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                    -std::numeric_limits<float>::infinity()}) {
    arena.ZeroGrad();
    for (size_t i = 0; i < arena.size(); ++i) arena.grads()[i] = 0.5f;
    arena.grads()[arena.info(1).offset + 2] = bad;
    const std::vector<float> before(arena.data(), arena.data() + arena.size());
    StepResult r = opt.Step(0.1f);
    EXPECT_FALSE(r.applied);
    EXPECT_EQ(std::vector<float>(arena.data(), arena.data() + arena.size()), before);
    for (float x : opt.m()) EXPECT_EQ(x, 0.0f);
  }
  EXPECT_EQ(opt.skipped_steps(), 3);
  EXPECT_EQ(opt.step(), 0);
}

TEST(AdamW, ClipsToGlobalNorm) {
  ParameterArena arena;
  arena.Add("a", {1}, Init::Zeros());
  arena.Add("b", {1}, Init::Zeros());
  arena.grads()[arena.info(0).offset] = 6.0f;
  arena.grads()[arena.info(1).offset] = 8.0f;
  EXPECT_DOUBLE_EQ(GradNorm(arena), 10.0);
  AdamW opt(arena, {0.9f, 0.999f, 1e-8f, 0.0f, 1.0f});
  StepResult r = opt.Step(0.1f);
  EXPECT_TRUE(r.applied);
  EXPECT_DOUBLE_EQ(r.grad_norm, 10.0);
  EXPECT_NEAR(r.clip_scale, 0.1f, 1e-6f);
  EXPECT_NEAR(opt.m()[arena.info(0).offset], 0.1f * 0.6f, 1e-6f);
}

TEST(AdamW, SkipsFrozenAndDoesNotDecayNoDecayParameters) {
  ParameterArena arena;
  arena.Add("frozen.w", {2}, Init::Constant(1.0f));
  arena.Add("bias", {2}, Init::Constant(1.0f), /*decay=*/false);
  arena.Add("w", {2}, Init::Constant(1.0f));
  arena.SetFrozen("frozen.");
  AdamW opt(arena, {0.9f, 0.999f, 1e-8f, 0.5f, 0.0f});
  ASSERT_TRUE(opt.Step(0.1f).applied);  // zero gradients: only decay acts
  EXPECT_EQ(arena.data()[arena.info(0).offset], 1.0f);
  EXPECT_EQ(arena.data()[arena.info(1).offset], 1.0f);
  EXPECT_NEAR(arena.data()[arena.info(2).offset], 0.95f, 1e-7f);
}

TEST(AdamW, OptionsValidation) {
  std::string error;
  EXPECT_TRUE(AdamWOptions{}.IsValid(&error));
  AdamWOptions bad;
  bad.beta1 = 1.0f;
  EXPECT_FALSE(bad.IsValid(&error));
  EXPECT_NE(error.find("beta1"), std::string::npos);
}

TEST(AdamW, FitsALinearModel) {
  ParameterArena arena(3);
  Linear fc(arena, "fc", 3, 1);
  tensor::Rng rng(1);
  Tensor x = tensor::RandomNormal({64, 3}, rng);
  std::vector<float> y(64);
  for (int i = 0; i < 64; ++i) {
    y[size_t(i)] = 2 * x.data()[i * 3] - x.data()[i * 3 + 1] + 0.5f * x.data()[i * 3 + 2] + 1;
  }
  Tensor target = Tensor::FromVector({64, 1}, y);
  AdamW opt(arena, {0.9f, 0.999f, 1e-8f, 0.0f, 0.0f});
  float first = 0, last = 0;
  for (int step = 0; step < 300; ++step) {
    arena.ZeroGrad();
    tensor::Tape tape;
    Tensor loss = tensor::MseLoss(fc.Forward(x), target);
    if (step == 0) first = loss.item();
    last = loss.item();
    tape.Backward(loss);
    opt.Step(0.05f);
  }
  EXPECT_LT(last, first * 1e-3f);
}

TEST(WarmupCosine, ShapeOfTheSchedule) {
  WarmupCosineSchedule s({1.0f, 0.1f, 10, 110});
  EXPECT_FLOAT_EQ(s.At(0), 0.1f);
  EXPECT_FLOAT_EQ(s.At(4), 0.5f);
  EXPECT_FLOAT_EQ(s.At(10), 1.0f);
  EXPECT_NEAR(s.At(60), 0.55f, 1e-6f);
  EXPECT_NEAR(s.At(110), 0.1f, 1e-7f);
  EXPECT_NEAR(s.At(1000), 0.1f, 1e-7f);
  for (int i = 11; i < 110; ++i) EXPECT_LE(s.At(i), s.At(i - 1));
  std::string error;
  EXPECT_FALSE((WarmupCosineOptions{1.0f, 2.0f, 0, 10}).IsValid(&error));
  EXPECT_NE(error.find("min_lr"), std::string::npos);
}

TEST(ParamEma, AveragesAndCopiesBack) {
  ParameterArena arena;
  arena.Add("w", {2}, Init::Constant(1.0f));
  ParamEma ema(arena, 0.9f);
  arena.data()[0] = 2.0f;
  ema.Update();
  EXPECT_NEAR(ema.values()[0], 1.1f, 1e-6f);
  EXPECT_FLOAT_EQ(ema.values()[1], 1.0f);
  ema.CopyTo(arena);
  EXPECT_NEAR(arena.data()[0], 1.1f, 1e-6f);
}

}  // namespace
}  // namespace wla3::nn
