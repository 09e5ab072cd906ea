#include "wla3/models/wlam/losses.h"

#include <cmath>

#include <gtest/gtest.h>

#include "wla3/tensor/tensor.h"

namespace wla3::models::wlam {
namespace {

TEST(WlamLosses, PatchTermIsTheMaskedSquaredErrorOfPatchifiedTargets) {
  // Two samples of a 1-channel 2x2 image, patch 2: one patch of 4 values each.
  Tensor pred = Tensor::FromVector({2, 1, 4}, {1, 2, 3, 4, 0, 0, 0, 0});
  Tensor target = Tensor::FromVector({2, 1, 2, 2}, {1, 1, 1, 1, 5, 5, 5, 5});
  LossTerm both = PatchTerm(pred, target, 2, {1.0f, 1.0f});
  // (0 + 1 + 4 + 9) + 4 * 25 = 114 over 8 elements.
  EXPECT_FLOAT_EQ(both.numerator.item(), 114.0f);
  EXPECT_DOUBLE_EQ(both.count, 8.0);
  LossTerm first = PatchTerm(pred, target, 2, {1.0f, 0.0f});
  EXPECT_FLOAT_EQ(first.numerator.item(), 14.0f);
  EXPECT_DOUBLE_EQ(first.count, 4.0);
  LossTerm none = PatchTerm(pred, target, 2, {0.0f, 0.0f});
  EXPECT_EQ(none.count, 0.0);
  EXPECT_FALSE(none.numerator.defined());
}

TEST(WlamLosses, KlMatchesTheClosedForm) {
  const float ln2 = std::log(2.0f);
  Tensor mu = Tensor::FromVector({2, 2}, {1, 0, 0, 0});
  Tensor logvar = Tensor::FromVector({2, 2}, {0, ln2, 0, 0});
  // Sample 0: 0.5 * ((1 + 1 - 1 - 0) + (2 + 0 - 1 - ln2)); sample 1 is N(0, I): 0.
  const float expected = 0.5f * (1.0f + 1.0f - ln2);
  LossTerm t = KlTerm(mu, logvar, {1.0f, 1.0f});
  EXPECT_NEAR(t.numerator.item(), expected, 1e-6);
  EXPECT_DOUBLE_EQ(t.count, 2.0);
  EXPECT_NEAR(KlTerm(mu, logvar, {0.0f, 1.0f}).numerator.item(), 0.0f, 1e-7);
}

TEST(WlamLosses, OverlapIsOneMinusTheCosineWithEpsilonInTheDenominator) {
  const float eps = 1e-3f;
  Tensor a = Tensor::FromVector({3, 2}, {1, 0, 2, 0, 1, 1});
  Tensor b = Tensor::FromVector({3, 2}, {1, 1, -3, 0, 2, 2});
  // Pair 0: 1 - 1 / (sqrt2 + eps); pair 1: 1 + 6 / (6 + eps); pair 2: 1 - 4 / (4 + eps).
  const double expected =
      (1 - 1 / (std::sqrt(2.0) + eps)) + (1 + 6 / (6 + eps)) + (1 - 4 / (4 + eps));
  LossTerm t = OverlapTerm(a, b, {1, 1, 1}, eps);
  EXPECT_NEAR(t.numerator.item(), expected, 1e-5);
  EXPECT_DOUBLE_EQ(t.count, 3.0);
  LossTerm masked = OverlapTerm(a, b, {0, 1, 0}, eps);
  EXPECT_NEAR(masked.numerator.item(), 1 + 6 / (6 + eps), 1e-5);
}

TEST(WlamLosses, OverlapGradientIsFiniteAtZeroAndMatchesFiniteDifferences) {
  std::vector<float> av = {0.3f, -0.2f, 0.5f}, bv = {0.1f, 0.4f, -0.3f};
  tensor::Tape tape;
  Tensor a = Tensor::FromVector({1, 3}, av, true);
  Tensor b = Tensor::FromVector({1, 3}, bv);
  tape.Backward(OverlapTerm(a, b, {1.0f}).numerator);
  std::vector<float> grad = a.GradToVector();
  for (int j = 0; j < 3; ++j) {
    auto eval = [&](float delta) {
      tensor::NoGradGuard ng;
      std::vector<float> x = av;
      x[j] += delta;
      return OverlapTerm(Tensor::FromVector({1, 3}, x), b, {1.0f}).numerator.item();
    };
    const float h = 1e-3f;
    EXPECT_NEAR(grad[j], (eval(h) - eval(-h)) / (2 * h), 2e-3) << "dim " << j;
  }
  tensor::Tape tape2;
  Tensor zero = Tensor::FromVector({1, 3}, {0, 0, 0}, true);
  tape2.Backward(OverlapTerm(zero, b, {1.0f}).numerator);
  for (float g : zero.GradToVector()) EXPECT_TRUE(std::isfinite(g));
}

}  // namespace
}  // namespace wla3::models::wlam
