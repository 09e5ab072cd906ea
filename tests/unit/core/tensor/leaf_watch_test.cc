// LeafWatch (leaf_watch.h): when the tape reports a watched leaf's gradient final.
#include "wla3/tensor/leaf_watch.h"

#include <gtest/gtest.h>

#include <vector>

#include "wla3/tensor/ops.h"
#include "wla3/tensor/tensor.h"

namespace wla3::tensor {
namespace {

// Leaves over caller-owned buffers, tagged {this, i}, and what the watch saw.
struct Leaves {
  explicit Leaves(int n, int64_t size = 4) : data(n), grad(n) {
    for (int i = 0; i < n; ++i) {
      data[i].assign(size_t(size), 0.0f);
      for (int64_t j = 0; j < size; ++j) data[i][size_t(j)] = 0.25f * float(i + 1) + 0.1f * j;
      grad[i].assign(size_t(size), 0.0f);
    }
  }
  Tensor View(int i, bool requires_grad = true) {
    return Tensor::Wrap({int64_t(data[i].size())}, data[i].data(), grad[i].data(), requires_grad,
                        {this, i});
  }
  // The callback: the order of reports and each gradient as it was when reported.
  std::function<void(int)> Recorder() {
    return [this](int leaf) {
      reported.push_back(leaf);
      at_report.push_back(grad[size_t(leaf)]);
    };
  }
  std::vector<std::vector<float>> data, grad;
  std::vector<int> reported;
  std::vector<std::vector<float>> at_report;
};

// Every reported gradient equals the final one: nothing wrote it after its report.
void ExpectReportedFinal(const Leaves& l) {
  for (size_t k = 0; k < l.reported.size(); ++k) {
    EXPECT_EQ(l.at_report[k], l.grad[size_t(l.reported[k])]) << "leaf " << l.reported[k];
  }
}

TEST(LeafWatch, ALeafUsedBySeveralOpsIsReportedOnceAfterItsLastContribution) {
  Leaves l(3);
  LeafWatch watch(&l, 3, l.Recorder());
  Tape tape;
  tape.Watch(&watch);
  Tensor a = l.View(0), b = l.View(1), c = l.View(2);
  // a is used first (entry 0) and again late; b only in the middle; c only last.
  Tensor h = Mul(a, a);      // 0
  Tensor u = Add(h, b);      // 1
  Tensor v = Mul(u, a);      // 2
  Tensor w = Mul(v, c);      // 3
  tape.Backward(SumAll(w));  // 4
  EXPECT_EQ((std::vector<int>{2, 1, 0}), l.reported);
  ExpectReportedFinal(l);
  // d/da sum(a^3 c + a b c) = 3 a^2 c + b c: a's gradient had all three contributions.
  for (size_t j = 0; j < 4; ++j) {
    const float av = l.data[0][j], bv = l.data[1][j], cv = l.data[2][j];
    EXPECT_FLOAT_EQ(3 * av * av * cv + bv * cv, l.grad[0][j]);
  }
}

TEST(LeafWatch, LeavesOfLaterLayersAreReportedWhileEarlierRulesAreStillToRun) {
  // A two-layer chain: the second layer's weight is final before the first's rule runs.
  Leaves l(2, 6);
  std::vector<float> w1_grad_when_w2_reported;
  LeafWatch watch(&l, 2, [&](int leaf) {
    l.reported.push_back(leaf);
    l.at_report.push_back(l.grad[size_t(leaf)]);
    if (leaf == 1) w1_grad_when_w2_reported = l.grad[0];
  });
  Tensor x = Tensor::FromVector({1, 6}, {0.1f, -0.2f, 0.05f, -0.05f, 0.02f, -0.3f});
  Tensor w1 = Tensor::Wrap({6, 1}, l.data[0].data(), l.grad[0].data(), true, {&l, 0});
  Tensor w2 = Tensor::Wrap({1, 6}, l.data[1].data(), l.grad[1].data(), true, {&l, 1});
  {
    Tape tape;
    tape.Watch(&watch);
    Tensor h = Tanh(MatMul(x, w1));
    Tensor y = MatMul(h, w2);
    tape.Backward(SumAll(y));
  }
  ASSERT_EQ((std::vector<int>{1, 0}), l.reported);
  EXPECT_EQ(std::vector<float>(6, 0.0f), w1_grad_when_w2_reported);
  EXPECT_NE(std::vector<float>(6, 0.0f), l.grad[0]);
  ExpectReportedFinal(l);
}

TEST(LeafWatch, UnusedAndFrozenLeavesAreReportedAtTheEndInIndexOrder) {
  Leaves l(5);
  LeafWatch watch(&l, 5, l.Recorder());
  Tape tape;
  tape.Watch(&watch);
  Tensor frozen = l.View(1, /*requires_grad=*/false);
  Tensor y = Mul(l.View(3), frozen);  // 0
  tape.Backward(SumAll(y));           // 1
  // 3 right after entry 0's rule; then 0, 1 (frozen), 2, 4 in ascending order.
  EXPECT_EQ((std::vector<int>{3, 0, 1, 2, 4}), l.reported);
  ExpectReportedFinal(l);
}

TEST(LeafWatch, TwoViewsWithOneTagAreOneLeaf) {
  Leaves l(1);
  LeafWatch watch(&l, 1, l.Recorder());
  Tape tape;
  tape.Watch(&watch);
  Tensor first = l.View(0), second = l.View(0);  // e.g. a layer applied twice
  Tensor y = Mul(Exp(first), second);
  tape.Backward(SumAll(y));
  EXPECT_EQ((std::vector<int>{0}), l.reported);
  ExpectReportedFinal(l);
}

TEST(LeafWatch, OtherGroupsAndIndicesOutOfRangeAreIgnored) {
  Leaves l(2), other(1);
  LeafWatch watch(&l, 1, l.Recorder());  // watches index 0 only
  Tape tape;
  tape.Watch(&watch);
  Tensor y = Add(Mul(l.View(1), other.View(0)), l.View(0));
  tape.Backward(SumAll(y));
  EXPECT_EQ((std::vector<int>{0}), l.reported);
}

TEST(LeafWatch, ReportsOncePerBackwardAndNothingAfterClear) {
  Leaves l(2);
  LeafWatch watch(&l, 2, l.Recorder());
  Tape tape;
  tape.Watch(&watch);
  tape.Backward(SumAll(Mul(l.View(0), l.View(1))));
  EXPECT_EQ((std::vector<int>{0, 1}), l.reported);  // both first used by entry 0, in order
  l.reported.clear();
  // The tape records again: a new pass with its own first uses.
  Tensor y = Add(Square(l.View(1)), l.View(0));
  tape.Backward(SumAll(y));
  EXPECT_EQ((std::vector<int>{0, 1}), l.reported);
  l.reported.clear();
  (void)Square(l.View(0));
  tape.Clear();
  EXPECT_TRUE(l.reported.empty());
  tape.Backward(SumAll(Square(l.View(1))));
  EXPECT_EQ((std::vector<int>{1, 0}), l.reported);  // the cleared use of 0 was forgotten
}

TEST(LeafWatch, AScopeBindsTheNextTapeButNotATapeNestedInIt) {
  Leaves l(1);
  LeafWatch watch(&l, 1, l.Recorder());
  {
    LeafWatchScope scope(&watch);
    EXPECT_EQ(&watch, LeafWatchScope::Current());
    Tape outer;
    EXPECT_EQ(&watch, outer.watch());
    {
      Tape inner;
      EXPECT_EQ(nullptr, inner.watch());
      inner.Backward(SumAll(Square(l.View(0))));
      EXPECT_TRUE(l.reported.empty());
    }
    outer.Backward(SumAll(Square(l.View(0))));
    EXPECT_EQ((std::vector<int>{0}), l.reported);
  }
  EXPECT_EQ(nullptr, LeafWatchScope::Current());
  EXPECT_EQ(nullptr, watch.tape());  // the outer tape is gone
  Tape later;
  EXPECT_EQ(nullptr, later.watch());  // no scope
}

TEST(LeafWatch, EitherMayBeDestroyedFirst) {
  Leaves l(1);
  auto watch = std::make_unique<LeafWatch>(&l, 1, l.Recorder());
  {
    Tape tape;
    tape.Watch(watch.get());
    watch.reset();
    EXPECT_EQ(nullptr, tape.watch());
    tape.Backward(SumAll(Square(l.View(0))));
  }
  EXPECT_TRUE(l.reported.empty());
  LeafWatch second(&l, 1, l.Recorder());
  {
    Tape tape;
    tape.Watch(&second);
    (void)Square(l.View(0));
  }  // destroyed before Backward: nothing reported, the watch unbound
  EXPECT_EQ(nullptr, second.tape());
  EXPECT_TRUE(l.reported.empty());
}

TEST(LeafWatch, AWatchServesOneTapeAtATime) {
  Leaves l(1);
  LeafWatch watch(&l, 1, l.Recorder());
  Tape a;
  a.Watch(&watch);
  Tape b;
  EXPECT_DEATH(b.Watch(&watch), "bound to another tape");
}

}  // namespace
}  // namespace wla3::tensor
