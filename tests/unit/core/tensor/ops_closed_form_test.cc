// Ops against values known in closed form.
#include <gtest/gtest.h>

#include <cmath>

#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {

std::vector<float> Grad(const Tensor& x, const Tensor& loss) {
  Tape* tape = Tape::Current();
  tape->Backward(loss);
  return x.GradToVector();
}

TEST(ClosedForm, SquareGradientIsTwoX) {
  Tensor x = Tensor::FromVector({4}, {-2, -0.5f, 0, 3}, true);
  Tape tape;
  const auto g = Grad(x, SumAll(Square(x)));
  for (int i = 0; i < 4; ++i) EXPECT_FLOAT_EQ(g[size_t(i)], 2.0f * x.data()[i]);
}

TEST(ClosedForm, ExpLogSqrtValues) {
  Tensor x = Tensor::FromVector({3}, {1, 4, 9});
  EXPECT_NEAR(Sqrt(x).data()[2], 3.0f, 1e-6f);
  EXPECT_NEAR(Log(x).data()[1], std::log(4.0f), 1e-6f);
  EXPECT_NEAR(Exp(Log(x)).data()[2], 9.0f, 1e-5f);
}

TEST(ClosedForm, ActivationValues) {
  Tensor x = Tensor::FromVector({3}, {-1, 0, 2});
  EXPECT_NEAR(Gelu(x).data()[2], 2.0f * 0.5f * (1.0f + std::erf(2.0f / std::sqrt(2.0f))), 1e-5f);
  EXPECT_NEAR(Sigmoid(x).data()[1], 0.5f, 1e-7f);
  EXPECT_NEAR(Silu(x).data()[0], -1.0f / (1.0f + std::exp(1.0f)), 1e-6f);
  EXPECT_NEAR(Tanh(x).data()[2], std::tanh(2.0f), 1e-6f);
  EXPECT_EQ(Relu(x).data()[0], 0.0f);
}

TEST(ClosedForm, SoftmaxOfEqualLogitsIsUniform) {
  Tensor x = Tensor::Full({2, 4}, 3.0f);
  for (float v : Softmax(x).ToVector()) EXPECT_NEAR(v, 0.25f, 1e-7f);
  for (float v : LogSoftmax(x).ToVector()) EXPECT_NEAR(v, std::log(0.25f), 1e-6f);
  // Large logits do not overflow.
  Tensor big = Tensor::FromVector({1, 2}, {1000, 1000});
  EXPECT_NEAR(Softmax(big).data()[0], 0.5f, 1e-7f);
}

TEST(ClosedForm, LayerNormHasZeroMeanUnitVariance) {
  Tensor x = Tensor::FromVector({1, 4}, {1, 2, 3, 4});
  const auto y = LayerNorm(x, Tensor(), Tensor(), 0.0f).ToVector();
  EXPECT_NEAR(y[0], -1.5f / std::sqrt(1.25f), 1e-6f);
  EXPECT_NEAR(y[0] + y[1] + y[2] + y[3], 0.0f, 1e-6f);
}

TEST(ClosedForm, MatMulAndLinear) {
  Tensor a = Tensor::FromVector({2, 2}, {1, 2, 3, 4});
  Tensor b = Tensor::FromVector({2, 2}, {5, 6, 7, 8});
  EXPECT_EQ(MatMul(a, b).ToVector(), (std::vector<float>{19, 22, 43, 50}));
  EXPECT_EQ(MatMul(a, b, true, false).ToVector(), (std::vector<float>{26, 30, 38, 44}));
  Tensor bias = Tensor::FromVector({2}, {1, -1});
  // x W^T + b with W = b's values.
  EXPECT_EQ(Linear(a, b, bias).ToVector(), (std::vector<float>{18, 22, 40, 52}));
}

TEST(ClosedForm, AttentionWithOneKeyReturnsItsValue) {
  Tensor q = Tensor::FromVector({1, 2, 2}, {1, 2, 3, 4});
  Tensor k = Tensor::FromVector({1, 1, 2}, {5, 6});
  Tensor v = Tensor::FromVector({1, 1, 2}, {7, -8});
  const auto out = ScaledDotProductAttention(q, k, v, 1).ToVector();
  EXPECT_EQ(out, (std::vector<float>{7, -8, 7, -8}));
  // Causal self-attention: the first query sees only the first key.
  Tensor x = Tensor::FromVector({1, 2, 2}, {1, 0, 0, 1});
  const auto c = ScaledDotProductAttention(x, x, x, 1, {{}, true}).ToVector();
  EXPECT_FLOAT_EQ(c[0], 1.0f);
  EXPECT_FLOAT_EQ(c[1], 0.0f);
}

TEST(ClosedForm, PermuteConcatSliceIndexSelect) {
  Tensor x = Tensor::FromVector({2, 3}, {0, 1, 2, 3, 4, 5});
  EXPECT_EQ(Transpose(x, 0, 1).ToVector(), (std::vector<float>{0, 3, 1, 4, 2, 5}));
  EXPECT_EQ(Concat({x, x}, 0).ToVector(), (std::vector<float>{0, 1, 2, 3, 4, 5, 0, 1, 2, 3, 4, 5}));
  EXPECT_EQ(Slice(x, 1, 1, 2).ToVector(), (std::vector<float>{1, 2, 4, 5}));
  EXPECT_EQ(IndexSelect(x, 0, {1, 1}).ToVector(), (std::vector<float>{3, 4, 5, 3, 4, 5}));
  Tensor img = Tensor::FromVector({1, 1, 2, 4}, {0, 1, 2, 3, 4, 5, 6, 7});
  EXPECT_EQ(Patchify(img, 2).ToVector(), (std::vector<float>{0, 1, 4, 5, 2, 3, 6, 7}));
}

TEST(ClosedForm, Im2ColWindowsWithPadding) {
  // One 2x3 single-channel image, 2x2 windows, stride 1, pad 1: a 3x4 grid of windows,
  // those on the border reading zeros.
  Tensor img = Tensor::FromVector({1, 2, 3, 1}, {1, 2, 3, 4, 5, 6});
  Tensor cols = Im2Col(img, 2, 1, 1);
  EXPECT_EQ(cols.shape(), (Shape{1, 12, 4}));
  const std::vector<float> v = cols.ToVector();
  EXPECT_EQ(std::vector<float>(v.begin(), v.begin() + 4), (std::vector<float>{0, 0, 0, 1}));
  // Window (1, 1) covers pixels (0..1, 0..1).
  EXPECT_EQ(std::vector<float>(v.begin() + 20, v.begin() + 24), (std::vector<float>{1, 2, 4, 5}));
  EXPECT_EQ(std::vector<float>(v.end() - 4, v.end()), (std::vector<float>{6, 0, 0, 0}));
  // Two channels stay interleaved per pixel; stride 2 without padding halves the grid.
  Tensor two = Tensor::FromVector({1, 2, 2, 2}, {1, 10, 2, 20, 3, 30, 4, 40});
  EXPECT_EQ(Im2Col(two, 2, 2, 0).ToVector(), (std::vector<float>{1, 10, 2, 20, 3, 30, 4, 40}));
}

TEST(ClosedForm, SumMeanOverAxes) {
  Tensor x = Tensor::FromVector({2, 3}, {0, 1, 2, 3, 4, 5});
  EXPECT_EQ(Sum(x, {0}).ToVector(), (std::vector<float>{3, 5, 7}));
  EXPECT_EQ(Mean(x, {1}, true).shape(), (Shape{2, 1}));
  EXPECT_EQ(Mean(x, {1}).ToVector(), (std::vector<float>{1, 4}));
  EXPECT_EQ(SumAll(x).item(), 15.0f);
}

TEST(ClosedForm, DropoutMaskIsSeededAndScaled) {
  Tensor m1 = DropoutMask({1000}, 0.25f, 9);
  Tensor m2 = DropoutMask({1000}, 0.25f, 9);
  EXPECT_EQ(m1.ToVector(), m2.ToVector());
  int zeros = 0;
  for (float v : m1.ToVector()) {
    EXPECT_TRUE(v == 0.0f || std::fabs(v - 1.0f / 0.75f) < 1e-6f);
    zeros += v == 0.0f;
  }
  EXPECT_NEAR(zeros, 250, 50);
  EXPECT_NE(DropoutMask({1000}, 0.25f, 10).ToVector(), m1.ToVector());
}

TEST(ClosedForm, LossesAndGaussianHelpers) {
  Tensor p = Tensor::FromVector({2, 2}, {1, 2, 3, 4});
  Tensor t = Tensor::FromVector({2, 2}, {0, 2, 3, 6});
  EXPECT_FLOAT_EQ(MseLoss(p, t).item(), 5.0f / 4.0f);
  Tensor mask = Tensor::FromVector({2, 1}, {0, 1});
  EXPECT_FLOAT_EQ(MaskedMse(p, t, mask).item(), 4.0f / 2.0f);
  EXPECT_FLOAT_EQ(MaskedMse(p, t, Tensor::Zeros({2, 1})).item(), 0.0f);
  EXPECT_DOUBLE_EQ(MaskCount(mask, p.shape()), 2.0);
  Tensor a = Tensor::FromVector({2, 2}, {1, 0, 1, 1});
  Tensor b = Tensor::FromVector({2, 2}, {0, 1, 2, 2});
  const auto cos = CosineSimilarity(a, b).ToVector();
  EXPECT_NEAR(cos[0], 0.0f, 1e-7f);
  EXPECT_NEAR(cos[1], 1.0f, 1e-6f);
  // KL(N(0, 1) || N(0, 1)) = 0; KL(N(1, 1) || N(0, 1)) = 0.5 per dim.
  Tensor mu = Tensor::FromVector({2, 2}, {0, 0, 1, 1});
  const auto kl = GaussianKlToStandardNormal(mu, Tensor::Zeros({2, 2})).ToVector();
  EXPECT_NEAR(kl[0], 0.0f, 1e-7f);
  EXPECT_NEAR(kl[1], 1.0f, 1e-6f);
  Tensor z = Reparameterize(mu, Tensor::Full({2, 2}, std::log(4.0f)), Tensor::Full({2, 2}, 1.0f));
  EXPECT_NEAR(z.data()[2], 3.0f, 1e-6f);
}

TEST(ClosedForm, NormalNoiseIsSeeded) {
  EXPECT_EQ(NormalNoise({64}, 1).ToVector(), NormalNoise({64}, 1).ToVector());
  EXPECT_NE(NormalNoise({64}, 1).ToVector(), NormalNoise({64}, 2).ToVector());
}

}  // namespace
}  // namespace wla3::tensor
