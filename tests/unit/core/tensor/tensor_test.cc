#include "wla3/tensor/tensor.h"

#include <gtest/gtest.h>

#include <cmath>

#include "wla3/tensor/ops.h"
#include "wla3/tensor/rng.h"
#include "wla3/tensor/threading.h"

namespace wla3::tensor {
namespace {

TEST(Shape, DimsNumelAndNegativeAxes) {
  Shape s{2, 3, 4};
  EXPECT_EQ(s.rank(), 3);
  EXPECT_EQ(s.numel(), 24);
  EXPECT_EQ(s.dim(-1), 4);
  EXPECT_EQ(s.rows(), 6);
  EXPECT_EQ(s.cols(), 4);
  EXPECT_EQ(Shape().numel(), 1);
  EXPECT_EQ(s.ToString(), "[2, 3, 4]");
  EXPECT_EQ(BroadcastShape({2, 1, 4}, {3, 1}), (Shape{2, 3, 4}));
}

TEST(Tape, RecordsOnlyWhenActiveAndNeeded) {
  Tensor x = Tensor::Full({3}, 2.0f, true);
  Tensor c = Tensor::Full({3}, 1.0f, false);
  {
    Tensor y = Mul(x, x);  // no tape: nothing recorded
    EXPECT_FALSE(y.requires_grad());
  }
  Tape tape;
  Tensor z = Add(c, c);  // no input needs a gradient
  EXPECT_FALSE(z.requires_grad());
  EXPECT_EQ(tape.size(), 0u);
  {
    NoGradGuard no_grad;
    EXPECT_FALSE(Mul(x, x).requires_grad());
    EXPECT_EQ(tape.size(), 0u);
  }
  Tensor y = SumAll(Mul(x, x));
  EXPECT_TRUE(y.requires_grad());
  EXPECT_EQ(tape.size(), 2u);
  tape.Backward(y);
  EXPECT_EQ(tape.size(), 0u);
  for (float g : x.GradToVector()) EXPECT_FLOAT_EQ(g, 4.0f);
}

TEST(Tape, GradientsAccumulateAcrossBackwardCalls) {
  Tensor x = Tensor::Full({2}, 3.0f, true);
  for (int i = 0; i < 2; ++i) {
    Tape tape;
    tape.Backward(SumAll(Scale(x, 2.0f)));
  }
  for (float g : x.GradToVector()) EXPECT_FLOAT_EQ(g, 4.0f);
}

TEST(Tape, DetachStopsGradient) {
  Tensor x = Tensor::Full({2}, 3.0f, true);
  Tape tape;
  // y = x * sg(x): dy/dx = sg(x) = 3, not 2x = 6.
  Tensor y = SumAll(Mul(x, x.Detach()));
  tape.Backward(y);
  for (float g : x.GradToVector()) EXPECT_FLOAT_EQ(g, 3.0f);
  EXPECT_EQ(x.Detach().data(), x.data());  // shares data
}

TEST(Tape, UnusedBranchesDoNotContribute) {
  Tensor x = Tensor::Full({2}, 1.0f, true);
  Tensor w = Tensor::Full({2}, 1.0f, true);
  Tape tape;
  Tensor unused = Exp(w);
  tape.Backward(SumAll(x));
  EXPECT_EQ(w.grad(), nullptr);
  EXPECT_NE(x.grad(), nullptr);
}

TEST(Tensor, WrapAccumulatesIntoCallerGradient) {
  std::vector<float> data{1, 2, 3}, grad{10, 10, 10};
  Tensor p = Tensor::Wrap({3}, data.data(), grad.data(), true);
  Tape tape;
  tape.Backward(SumAll(Square(p)));
  EXPECT_FLOAT_EQ(grad[0], 12.0f);
  EXPECT_FLOAT_EQ(grad[2], 16.0f);
  Tensor frozen = Tensor::Wrap({3}, data.data(), nullptr, false);
  Tape tape2;
  EXPECT_FALSE(SumAll(Square(frozen)).requires_grad());
}

TEST(Tensor, ReshapeAliasesData) {
  Tensor x = Tensor::FromVector({2, 3}, {1, 2, 3, 4, 5, 6});
  Tensor r = Reshape(x, {3, 2});
  EXPECT_EQ(r.data(), x.data());
  EXPECT_EQ(r.shape(), (Shape{3, 2}));
}

TEST(Tensor, PoolReusesBuffers) {
  ReleasePooledMemory();
  const float* first;
  {
    Tensor a = Tensor::Zeros({1000, 7});
    first = a.data();
  }
  EXPECT_GE(PooledBytes(), 7000u * sizeof(float));
  Tensor b = Tensor::Zeros({7, 1000});
  EXPECT_EQ(b.data(), first);
}

TEST(Rng, DeterministicAndRestorable) {
  Rng a(42), b(42);
  for (int i = 0; i < 10; ++i) EXPECT_EQ(a.NextU64(), b.NextU64());
  const Rng::State saved = a.state();
  const float n1 = a.Normal();
  a.set_state(saved);
  EXPECT_EQ(a.Normal(), n1);
  double mean = 0, var = 0;
  Rng c(7);
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const double v = c.Normal();
    mean += v;
    var += v * v;
  }
  mean /= n;
  var = var / n - mean * mean;
  EXPECT_NEAR(mean, 0.0, 0.03);
  EXPECT_NEAR(var, 1.0, 0.05);
}

// Forward and backward of a small attention block at 1 and 2 threads: every kernel
// splits work so that each output element is computed in the same order.
std::vector<float> RunBlock(int threads) {
  SetNumThreads(threads);
  Rng rng(3);
  Tensor x = RandomNormal({4, 50, 64}, rng);
  x.set_requires_grad(true);
  Tensor w = RandomNormal({192, 64}, rng, 0.1f);
  w.set_requires_grad(true);
  Tensor w2 = RandomNormal({256, 64}, rng, 0.1f);
  w2.set_requires_grad(true);
  Tape tape;
  Tensor h = LayerNorm(x, Tensor(), Tensor());
  Tensor a = SelfAttentionPacked(Linear(h, w, Tensor()), 4);
  Tensor loss = MeanAll(Square(LinearGelu(Add(a, x), w2, Tensor())));
  tape.Backward(loss);
  std::vector<float> out = x.GradToVector();
  const std::vector<float> gw = w.GradToVector();
  out.insert(out.end(), gw.begin(), gw.end());
  out.push_back(loss.item());
  return out;
}

TEST(Threading, ResultsDoNotDependOnThreadCount) {
  const int saved = NumThreads();
  const std::vector<float> one = RunBlock(1);
  const std::vector<float> two = RunBlock(2);
  SetNumThreads(saved);
  ASSERT_EQ(one.size(), two.size());
  for (size_t i = 0; i < one.size(); ++i) {
    ASSERT_NEAR(one[i], two[i], 1e-6f * (1.0f + std::fabs(one[i]))) << i;
  }
}

}  // namespace
}  // namespace wla3::tensor
