#include <gtest/gtest.h>

#include <cmath>

#include "wla3/stages/regress_stage.h"

#pragma GCC diagnostic ignored "-Wmissing-field-initializers"

namespace wla3::stages {
namespace {

TEST(RegressDataset, IsAPureFunctionOfTheSeed) {
  RegressModel a({.seed = 3}), b({.seed = 3}), c({.seed = 4});
  float xa[8], ya[2], ma[2], xb[8], yb[2], mb[2], xc[8], yc[2], mc[2];
  a.Sample(17, xa, ya, ma);
  b.Sample(17, xb, yb, mb);
  c.Sample(17, xc, yc, mc);
  for (int j = 0; j < 8; ++j) EXPECT_EQ(xa[j], xb[j]);
  EXPECT_EQ(ya[0], yb[0]);
  EXPECT_NE(xa[0], xc[0]);
  EXPECT_EQ(a.BatchIndex(5, 9), b.BatchIndex(5, 9));
  EXPECT_EQ(a.arena().Hash(), b.arena().Hash());  // initialisation from the seed
  EXPECT_NE(a.arena().Hash(), c.arena().Hash());
}

TEST(RegressDataset, TargetsFollowTheDocumentedFormulasAndMaskAQuarter) {
  RegressModel m({.seed = 11, .dataset_size = 4000});
  int masked = 0;
  for (int i = 0; i < 4000; ++i) {
    float x[8], y[2], mask[2];
    m.Sample(i, x, y, mask);
    float smooth = 0;
    for (int j = 0; j < 8; ++j) {
      ASSERT_GE(x[j], -1.0f);
      ASSERT_LT(x[j], 1.0f);
      smooth += (1.0f + j / 8.0f) * std::sin(1.5f * x[j]);
    }
    EXPECT_FLOAT_EQ(smooth / 8, y[0]);
    EXPECT_EQ(1.0f, mask[0]);
    if (mask[1] == 0.0f) {
      ++masked;
      EXPECT_EQ(0.0f, y[1]);
    } else {
      EXPECT_FLOAT_EQ(x[0] * x[1] + 0.5f * x[2], y[1]);
    }
  }
  EXPECT_NEAR(1000, masked, 100);
}

TEST(RegressModel, ShardsSumToTheFullBatch) {
  // Counts and numerators of [0, B) equal the sums over any split: what the loop's
  // global sums rely on.
  RegressModel m({.seed = 2, .global_batch = 30});
  float c_all[2], n_all[2], c_a[2], n_a[2], c_b[2], n_b[2];
  m.Forward(4, 0, 30, c_all, n_all);
  m.Forward(4, 0, 13, c_a, n_a);
  m.Forward(4, 13, 30, c_b, n_b);
  EXPECT_EQ(c_all[0], c_a[0] + c_b[0]);
  EXPECT_EQ(c_all[1], c_a[1] + c_b[1]);
  EXPECT_NEAR(n_all[0], n_a[0] + n_b[0], 1e-5 * n_all[0]);
  EXPECT_NEAR(n_all[1], n_a[1] + n_b[1], 1e-5 * n_all[1]);
}

}  // namespace
}  // namespace wla3::stages
