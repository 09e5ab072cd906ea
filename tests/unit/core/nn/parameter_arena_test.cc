#include "wla3/nn/parameter_arena.h"

#include <gtest/gtest.h>

#include "wla3/nn/layers.h"
#include "wla3/tensor/ops.h"

namespace wla3::nn {
namespace {

TEST(ParameterArena, ViewsAliasOneBuffer) {
  ParameterArena arena(1);
  const ParamId a = arena.Add("a", {2, 3}, Init::Ones());
  const ParamId b = arena.Add("b", {5}, Init::Zeros(), false);
  EXPECT_EQ(arena.info(a).offset, 0u);
  EXPECT_EQ(arena.info(b).offset % 16, 0u);  // 64-byte aligned
  EXPECT_EQ(arena.num_parameters(), 11u);
  Tensor va = arena.View(a);
  EXPECT_EQ(va.data(), arena.data());
  EXPECT_EQ(va.grad(), arena.grads());
  EXPECT_EQ(arena.View(b).data(), arena.data() + arena.info(b).offset);
  va.data()[4] = 7.0f;
  EXPECT_EQ(arena.data()[4], 7.0f);
  EXPECT_TRUE(arena.sealed());
  EXPECT_EQ(arena.Find("b"), b);
  EXPECT_EQ(arena.Find("c"), -1);
}

TEST(ParameterArena, GradientsLandInTheFlatBuffer) {
  ParameterArena arena(1);
  Linear fc(arena, "fc", 3, 2);
  Tensor x = Tensor::Full({4, 3}, 1.0f);
  arena.ZeroGrad();
  {
    tensor::Tape tape;
    tape.Backward(tensor::SumAll(fc.Forward(x)));
  }
  // d/dW sum(x W^T + b) = column sums of x = 4 per weight; d/db = 4.
  const ParamInfo& w = arena.info(arena.Find("fc.weight"));
  for (size_t i = 0; i < w.size; ++i) EXPECT_FLOAT_EQ(arena.grads()[w.offset + i], 4.0f);
  const ParamInfo& bias = arena.info(arena.Find("fc.bias"));
  EXPECT_FLOAT_EQ(arena.grads()[bias.offset], 4.0f);
}

TEST(ParameterArena, InitDependsOnlyOnSeedAndName) {
  ParameterArena a(5), b(5), c(6);
  a.Add("x", {8}, Init::Normal(0, 1));
  b.Add("other", {3}, Init::Normal(0, 1));
  b.Add("x", {8}, Init::Normal(0, 1));
  c.Add("x", {8}, Init::Normal(0, 1));
  const float* xa = a.data() + a.info(a.Find("x")).offset;
  const float* xb = b.data() + b.info(b.Find("x")).offset;
  const float* xc = c.data() + c.info(c.Find("x")).offset;
  for (int i = 0; i < 8; ++i) EXPECT_EQ(xa[i], xb[i]);
  EXPECT_NE(xa[0], xc[0]);
}

TEST(ParameterArena, FrozenSubModuleGetsNoGradientAndIsNotCopied) {
  ParameterArena arena(2);
  Linear frozen(arena, "wlam.enc", 3, 3);
  Linear head(arena, "head", 3, 1);
  EXPECT_EQ(arena.SetFrozen("wlam."), 2);
  const float* before = arena.data();
  Tensor x = Tensor::Full({2, 3}, 0.5f, true);
  arena.ZeroGrad();
  {
    tensor::Tape tape;
    tape.Backward(tensor::SumAll(head.Forward(frozen.Forward(x))));
  }
  EXPECT_EQ(arena.data(), before);
  EXPECT_FALSE(frozen.weight().requires_grad());
  EXPECT_EQ(frozen.weight().data(),
            arena.data() + arena.info(arena.Find("wlam.enc.weight")).offset);
  const ParamInfo& fw = arena.info(arena.Find("wlam.enc.weight"));
  for (size_t i = 0; i < fw.size; ++i) EXPECT_EQ(arena.grads()[fw.offset + i], 0.0f);
  // The gradient still flows through the frozen layer to its input and to the head.
  EXPECT_NE(x.grad(), nullptr);
  const ParamInfo& hw = arena.info(arena.Find("head.weight"));
  EXPECT_NE(arena.grads()[hw.offset], 0.0f);
}

TEST(ParameterArena, HashAndCopyMatching) {
  ParameterArena a(1), b(1), big(9);
  a.Add("w", {4}, Init::Uniform(-1, 1));
  b.Add("w", {4}, Init::Uniform(-1, 1));
  EXPECT_EQ(a.Hash(), b.Hash());
  b.data()[0] += 1.0f;
  EXPECT_NE(a.Hash(), b.Hash());
  big.Add("pre.w", {4}, Init::Zeros());
  big.Add("other", {2}, Init::Zeros());
  auto copied = big.CopyMatchingFrom(a, "pre.");
  ASSERT_TRUE(copied.ok());
  EXPECT_EQ(*copied, 1);
  EXPECT_EQ(big.data()[0], a.data()[0]);
  ParameterArena wrong(1);
  wrong.Add("w", {5}, Init::Zeros());
  auto bad = big.CopyMatchingFrom(wrong, "pre.");
  EXPECT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("pre.w"), std::string::npos);
  // What the copy from `a` left alone: "other", which has no source.
  EXPECT_EQ(std::vector<std::string>{"other"}, big.MissingFrom(a, "pre."));
  EXPECT_EQ((std::vector<std::string>{"pre.w", "other"}), big.MissingFrom(a));
  EXPECT_TRUE(a.MissingFrom(b).empty());
}

TEST(ParameterArena, AddAfterViewIsABrokenInvariant) {
  ParameterArena arena;
  const ParamId a = arena.Add("a", {1}, Init::Zeros());
  (void)arena.View(a);
  EXPECT_DEATH(arena.Add("b", {1}, Init::Zeros()), "after the first View");
}

}  // namespace
}  // namespace wla3::nn
