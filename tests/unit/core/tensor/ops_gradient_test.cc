// Every op's gradient against central finite differences, on small random shapes
// including broadcast and masked cases.
#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include "gradient_check.h"
#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {

using testing::ExpectGradientsMatch;
using testing::GradCheckOptions;
using testing::RandomAwayFromZero;
using testing::RandomTensor;
using V = std::vector<Tensor>;

// The checker itself must flag a wrong rule: x * sg(x) has tape gradient x but
// numeric gradient 2x.
TEST(GradientChecker, DetectsAWrongGradient) {
  EXPECT_NONFATAL_FAILURE(ExpectGradientsMatch([](const V& x) { return Mul(x[0], x[0].Detach()); },
                                               {RandomTensor({1}, 1, 0.5f, 1.0f)}),
                          "analytic");
}

TEST(OpGradients, BinaryOpsSameShape) {
  const Shape s{2, 3, 4};
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Add(x[0], x[1]); },
                                    {RandomTensor(s, 1), RandomTensor(s, 2)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Sub(x[0], x[1]); },
                                    {RandomTensor(s, 3), RandomTensor(s, 4)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Mul(x[0], x[1]); },
                                    {RandomTensor(s, 5), RandomTensor(s, 6)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Div(x[0], x[1]); },
                                    {RandomTensor(s, 7), RandomTensor(s, 8, 0.5f, 2.0f)}));
}

TEST(OpGradients, BinaryOpsBroadcast) {
  // Trailing-dim, middle-dim, leading-dim and scalar broadcasts, on either side.
  const std::vector<std::pair<Shape, Shape>> cases = {
      {{2, 3, 4}, {4}}, {{2, 3, 4}, {3, 1}}, {{2, 1, 4}, {1, 3, 1}},
      {{3}, {2, 3}},    {{2, 3}, {}},        {{2, 2, 3, 2}, {2, 1, 1}}};
  uint64_t seed = 10;
  for (const auto& [sa, sb] : cases) {
    const std::string what = sa.ToString() + " with " + sb.ToString();
    EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Add(x[0], x[1]); },
                                      {RandomTensor(sa, ++seed), RandomTensor(sb, ++seed)}, {},
                                      "add " + what));
    EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Sub(x[0], x[1]); },
                                      {RandomTensor(sa, ++seed), RandomTensor(sb, ++seed)}, {},
                                      "sub " + what));
    EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Mul(x[0], x[1]); },
                                      {RandomTensor(sa, ++seed), RandomTensor(sb, ++seed)}, {},
                                      "mul " + what));
    EXPECT_EQ(0,
              ExpectGradientsMatch([](const V& x) { return Div(x[0], x[1]); },
                                   {RandomTensor(sa, ++seed), RandomTensor(sb, ++seed, 0.5f, 2.0f)},
                                   {}, "div " + what));
  }
}

TEST(OpGradients, SameTensorOnBothSides) {
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Mul(x[0], x[0]); },
                                    {RandomTensor({3, 4}, 40)}));
}

TEST(OpGradients, ScalarOps) {
  const Shape s{3, 5};
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Scale(x[0], -2.5f); },
                                    {RandomTensor(s, 41)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return AddScalar(x[0], 3.0f); },
                                    {RandomTensor(s, 42)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Neg(x[0]); }, {RandomTensor(s, 43)}));
}

TEST(OpGradients, UnaryMath) {
  const Shape s{2, 3, 5};
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Exp(x[0]); }, {RandomTensor(s, 50)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Log(x[0]); },
                                    {RandomTensor(s, 51, 0.5f, 3.0f)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Sqrt(x[0]); },
                                    {RandomTensor(s, 52, 0.5f, 3.0f)}));
  EXPECT_EQ(0,
            ExpectGradientsMatch([](const V& x) { return Square(x[0]); }, {RandomTensor(s, 53)}));
}

TEST(OpGradients, Activations) {
  const Shape s{4, 7};
  EXPECT_EQ(
      0, ExpectGradientsMatch([](const V& x) { return Relu(x[0]); }, {RandomAwayFromZero(s, 60)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Gelu(x[0]); },
                                    {RandomTensor(s, 61, -3.0f, 3.0f)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Silu(x[0]); },
                                    {RandomTensor(s, 62, -3.0f, 3.0f)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Tanh(x[0]); },
                                    {RandomTensor(s, 63, -2.0f, 2.0f)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Sigmoid(x[0]); },
                                    {RandomTensor(s, 64, -3.0f, 3.0f)}));
}

TEST(OpGradients, MatMulAllTransposes) {
  for (int ta = 0; ta < 2; ++ta) {
    for (int tb = 0; tb < 2; ++tb) {
      const Shape sa = ta ? Shape{2, 4, 3} : Shape{2, 3, 4};
      const Shape sb = tb ? Shape{2, 5, 4} : Shape{2, 4, 5};
      EXPECT_EQ(0, ExpectGradientsMatch(
                       [ta, tb](const V& x) { return MatMul(x[0], x[1], ta, tb); },
                       {RandomTensor(sa, 70 + ta), RandomTensor(sb, 72 + tb)}, {},
                       "batched ta=" + std::to_string(ta) + " tb=" + std::to_string(tb)));
      // A rank-2 right operand is shared by every batch entry.
      const Shape sb2 = tb ? Shape{5, 4} : Shape{4, 5};
      EXPECT_EQ(
          0, ExpectGradientsMatch([ta, tb](const V& x) { return MatMul(x[0], x[1], ta, tb); },
                                  {RandomTensor(sa, 74 + ta), RandomTensor(sb2, 76 + tb)}, {},
                                  "shared ta=" + std::to_string(ta) + " tb=" + std::to_string(tb)));
    }
  }
  EXPECT_EQ(0,
            ExpectGradientsMatch([](const V& x) { return MatMul(x[0], x[1]); },
                                 {RandomTensor({2, 2, 3, 4}, 78), RandomTensor({2, 2, 4, 2}, 79)}));
}

TEST(OpGradients, LinearWithAndWithoutBias) {
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [](const V& x) { return Linear(x[0], x[1], x[2]); },
                   {RandomTensor({2, 3, 4}, 80), RandomTensor({5, 4}, 81), RandomTensor({5}, 82)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Linear(x[0], x[1], Tensor()); },
                                    {RandomTensor({3, 4}, 83), RandomTensor({2, 4}, 84)}));
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [](const V& x) { return LinearGelu(x[0], x[1], x[2]); },
                   {RandomTensor({2, 3, 4}, 85), RandomTensor({5, 4}, 86), RandomTensor({5}, 87)}));
}

TEST(OpGradients, ShapeOps) {
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [](const V& x) {
                     return Reshape(x[0], {6, 4});
                   },
                   {RandomTensor({2, 3, 4}, 90)}));
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [](const V& x) {
                     return Permute(x[0], {2, 0, 3, 1});
                   },
                   {RandomTensor({2, 3, 4, 2}, 91)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Transpose(x[0], 0, -1); },
                                    {RandomTensor({3, 2, 4}, 92)}));
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [](const V& x) {
                     return Concat({x[0], x[1], x[0]}, 1);
                   },
                   {RandomTensor({2, 3, 2}, 93), RandomTensor({2, 1, 2}, 94)}));
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [](const V& x) {
                     return Concat({x[0], x[1]}, -1);
                   },
                   {RandomTensor({2, 3}, 95), RandomTensor({2, 2}, 96)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Slice(x[0], 1, 1, 2); },
                                    {RandomTensor({2, 4, 3}, 97)}));
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [](const V& x) {
                     return IndexSelect(x[0], 1, {2, 0, 2, 1});
                   },
                   {RandomTensor({2, 3, 2}, 98)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Patchify(x[0], 2); },
                                    {RandomTensor({2, 2, 4, 6}, 99)}));
  // Overlapping windows (stride < kernel) with padding: gradients of shared pixels add.
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Im2Col(x[0], 3, 1, 1); },
                                    {RandomTensor({2, 4, 5, 2}, 97)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Im2Col(x[0], 3, 2, 1); },
                                    {RandomTensor({1, 5, 6, 3}, 96)}));
}

TEST(OpGradients, Reductions) {
  const Shape s{2, 3, 4};
  EXPECT_EQ(
      0, ExpectGradientsMatch([](const V& x) { return Sum(x[0], {1}); }, {RandomTensor(s, 100)}));
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [](const V& x) {
                     return Sum(x[0], {0, 2}, true);
                   },
                   {RandomTensor(s, 101)}));
  EXPECT_EQ(
      0, ExpectGradientsMatch([](const V& x) { return Mean(x[0], {-1}); }, {RandomTensor(s, 102)}));
  EXPECT_EQ(0,
            ExpectGradientsMatch([](const V& x) { return SumAll(x[0]); }, {RandomTensor(s, 103)}));
  EXPECT_EQ(0,
            ExpectGradientsMatch([](const V& x) { return MeanAll(x[0]); }, {RandomTensor(s, 104)}));
}

TEST(OpGradients, SoftmaxAndLayerNorm) {
  const Shape s{3, 2, 5};
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Softmax(x[0]); },
                                    {RandomTensor(s, 110, -2.0f, 2.0f)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return LogSoftmax(x[0]); },
                                    {RandomTensor(s, 111, -2.0f, 2.0f)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return LayerNorm(x[0], x[1], x[2]); },
                                    {RandomTensor(s, 112, -2.0f, 2.0f), RandomTensor({5}, 113),
                                     RandomTensor({5}, 114)}));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return LayerNorm(x[0], Tensor(), Tensor()); },
                                    {RandomTensor(s, 115, -2.0f, 2.0f)}));
}

TEST(OpGradients, AttentionSelfCrossMaskedCausal) {
  const int heads = 2;
  // Self-attention, no mask.
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [](const V& x) { return ScaledDotProductAttention(x[0], x[1], x[2], 2); },
                   {RandomTensor({2, 3, 4}, 120), RandomTensor({2, 3, 4}, 121),
                    RandomTensor({2, 3, 4}, 122)},
                   {}, "self"));
  // Cross-attention with a key-padding mask [B, 1, Sk] (one batch entry's last two keys
  // blocked) and a query row with every key blocked.
  Tensor pad = Tensor::FromVector({2, 1, 5}, {1, 1, 1, 0, 0, 1, 1, 1, 1, 1});
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [pad](const V& x) {
                     return ScaledDotProductAttention(x[0], x[1], x[2], 2, {pad, false});
                   },
                   {RandomTensor({2, 3, 4}, 123), RandomTensor({2, 5, 4}, 124),
                    RandomTensor({2, 5, 4}, 125)},
                   {}, "cross padded"));
  Tensor full = Tensor::FromVector({2, 3}, {1, 0, 1, 0, 0, 0});
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [full](const V& x) {
                     return ScaledDotProductAttention(x[0], x[1], x[2], 1, {full, false});
                   },
                   {RandomTensor({1, 2, 4}, 126), RandomTensor({1, 3, 4}, 127),
                    RandomTensor({1, 3, 4}, 128)},
                   {}, "blocked row"));
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [heads](const V& x) {
                     return SelfAttentionPacked(x[0], heads, {{}, true});
                   },
                   {RandomTensor({2, 4, 12}, 129)}, {}, "packed causal"));
  EXPECT_EQ(0,
            ExpectGradientsMatch(
                [heads](const V& x) { return CrossAttentionPacked(x[0], x[1], heads); },
                {RandomTensor({2, 3, 4}, 130), RandomTensor({2, 4, 8}, 131)}, {}, "cross packed"));
}

TEST(OpGradients, DropoutWithSeededMask) {
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return Dropout(x[0], 0.3f, 77); },
                                    {RandomTensor({4, 8}, 140)}));
}

TEST(OpGradients, Losses) {
  const Shape s{3, 4};
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return MseLoss(x[0], x[1]); },
                                    {RandomTensor(s, 150), RandomTensor(s, 151)}));
  Tensor mask = Tensor::FromVector({3, 1}, {1, 0, 1});
  EXPECT_EQ(0,
            ExpectGradientsMatch([mask](const V& x) { return MaskedMse(x[0], x[1], mask); },
                                 {RandomTensor(s, 152), RandomTensor(s, 153)}, {}, "masked mse"));
  EXPECT_EQ(0, ExpectGradientsMatch(
                   [mask](const V& x) { return MaskedMse(x[0], x[1], mask, 7.0f); },
                   {RandomTensor(s, 154), RandomTensor(s, 155)}, {}, "masked mse global"));
  EXPECT_EQ(0, ExpectGradientsMatch([](const V& x) { return CosineSimilarity(x[0], x[1]); },
                                    {RandomTensor({2, 3, 5}, 156), RandomTensor({2, 3, 5}, 157)}));
  EXPECT_EQ(0,
            ExpectGradientsMatch([](const V& x) { return GaussianKlToStandardNormal(x[0], x[1]); },
                                 {RandomTensor({3, 4}, 158), RandomTensor({3, 4}, 159)}));
  Tensor noise = NormalNoise({3, 4}, 5);
  EXPECT_EQ(0,
            ExpectGradientsMatch([noise](const V& x) { return Reparameterize(x[0], x[1], noise); },
                                 {RandomTensor({3, 4}, 160), RandomTensor({3, 4}, 161)}));
}

TEST(OpGradients, Composite) {
  // A small chain mixing broadcast, matmul, norm and reductions.
  EXPECT_EQ(0,
            ExpectGradientsMatch(
                [](const V& x) {
                  Tensor h = Gelu(Add(MatMul(x[0], x[1]), x[2]));
                  Tensor n = LayerNorm(h, Tensor(), Tensor());
                  return Mean(Mul(n, Softmax(h)), {1});
                },
                {RandomTensor({2, 3, 4}, 170), RandomTensor({4, 6}, 171), RandomTensor({6}, 172)}));
}

}  // namespace
}  // namespace wla3::tensor
