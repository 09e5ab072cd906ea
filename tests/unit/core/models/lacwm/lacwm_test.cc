#include "wla3/models/lacwm/lacwm.h"

#include <gtest/gtest.h>

#include <cmath>

#include "wla3/models/gpm/tokenizer.h"
#include "wla3/nn/optimizer.h"
#include "wla3/tensor/rng.h"

namespace wla3::models::lacwm {
namespace {

using tensor::Tensor;

LacwmOptions Tiny() {
  LacwmOptions o = LacwmOptions::Preset("tiny").value();
  o.dim = 32;
  o.layers = 1;
  o.horizon = 3;
  o.feature_dim = 8;
  o.image_size = 16;
  o.max_words = 6;
  o.vocabulary =
      gpm::Tokenizer::Build({"place the eraser on the shelf", "move the book"}).Serialize();
  return o;
}

LacwmBatch RandomBatch(const LacwmOptions& o, int64_t n, uint64_t seed) {
  LacwmBatch b(o, n);
  tensor::Rng rng(seed);
  for (float& v : b.frame) v = rng.Uniform();
  for (float& v : b.future) v = rng.Uniform();
  for (float& v : b.latents) v = rng.Normal();
  for (float& v : b.noise) v = rng.Normal();
  for (float& v : b.tau) v = rng.Uniform();
  gpm::Tokenizer tok = gpm::Tokenizer::Parse(o.vocabulary).value();
  for (int64_t i = 0; i < n; ++i) {
    std::vector<int64_t> ids =
        tok.Encode(i % 2 ? "move the book" : "place the eraser on the shelf", o.max_words);
    std::copy(ids.begin(), ids.end(), b.words.begin() + i * o.max_words);
  }
  return b;
}

// Largest absolute difference of two equally long vectors.
float MaxAbsDiff(const std::vector<float>& a, const std::vector<float>& b) {
  float m = 0;
  for (size_t i = 0; i < a.size(); ++i) m = std::max(m, std::fabs(a[i] - b[i]));
  return m;
}

TEST(LacwmOptions, ConfigRoundTrips) {
  LacwmOptions o = Tiny();
  Expected<LacwmOptions> p = LacwmOptions::FromConfigString(o.ConfigString());
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(o.ConfigString(), p->ConfigString());
  EXPECT_FALSE(LacwmOptions::FromConfigString("gpm_mid variant=full").ok());
  o.horizon = 1;
  EXPECT_FALSE(o.Validate().ok());
}

TEST(LacwmConditions, FourModesAppearAtTheConfiguredRates) {
  LacwmOptions o = Tiny();
  o.p_drop_language = 0.3f;
  o.p_drop_latent = 0.6f;
  int counts[2][2] = {{0, 0}, {0, 0}};
  const int n = 40000;
  for (int i = 0; i < n; ++i) {
    ConditionMode m = SampleConditionMode(tensor::HashCounter(99, static_cast<uint64_t>(i)), o);
    ++counts[m.language][m.latent];
  }
  const double both = 0.7 * 0.4, language = 0.7 * 0.6, latent = 0.3 * 0.4, observation = 0.3 * 0.6;
  EXPECT_NEAR(both, counts[1][1] / double(n), 0.01);
  EXPECT_NEAR(language, counts[1][0] / double(n), 0.01);
  EXPECT_NEAR(latent, counts[0][1] / double(n), 0.01);
  EXPECT_NEAR(observation, counts[0][0] / double(n), 0.01);
  // Rates 0 and 1 are exact.
  o.p_drop_language = 0.0f;
  o.p_drop_latent = 1.0f;
  for (int i = 0; i < 1000; ++i) {
    ConditionMode m = SampleConditionMode(static_cast<uint64_t>(i), o);
    EXPECT_TRUE(m.language);
    EXPECT_FALSE(m.latent);
  }
}

TEST(LacwmLosses, VelocityAndTemporalTermsMatchHandComputedSums) {
  LacwmOptions o = Tiny();
  const int64_t n = 2, H = o.horizon, P = o.patches(), F = o.feature_dim;
  std::vector<float> hat(static_cast<size_t>(n * H * P * F)), star(hat.size());
  for (size_t i = 0; i < hat.size(); ++i) {
    hat[i] = std::sin(0.37f * float(i));
    star[i] = std::cos(0.11f * float(i));
  }
  LacwmOutput out{Tensor::FromVector({n, H * P, F}, hat), Tensor::FromVector({n, H * P, F}, star)};
  LacwmLossSums l = LacwmLosses(out, o);
  double vel = 0, tmp = 0;
  auto at = [&](const std::vector<float>& v, int64_t b, int64_t i, int64_t p, int64_t f) {
    return double(v[static_cast<size_t>(((b * H + i) * P + p) * F + f)]);
  };
  for (int64_t b = 0; b < n; ++b)
    for (int64_t i = 0; i < H; ++i)
      for (int64_t p = 0; p < P; ++p)
        for (int64_t f = 0; f < F; ++f) {
          const double d = at(hat, b, i, p, f) - at(star, b, i, p, f);
          vel += d * d;
          if (i + 1 < H) {
            const double dh = at(hat, b, i + 1, p, f) - at(hat, b, i, p, f);
            const double ds = at(star, b, i + 1, p, f) - at(star, b, i, p, f);
            tmp += (dh - ds) * (dh - ds);
          }
        }
  EXPECT_NEAR(vel, l.velocity.item(), 1e-3 * vel);
  EXPECT_NEAR(tmp, l.temporal.item(), 1e-3 * tmp);
  EXPECT_EQ(double(n * H * P * F), l.count_velocity);
  EXPECT_EQ(double(n * (H - 1) * P * F), l.count_temporal);
}

TEST(LacwmModel, DroppedConditionsAreInvisibleAndKeptOnesMatter) {
  LacwmOptions o = Tiny();
  nn::ParameterArena arena(5);
  LacwmModel wm(arena, o);
  tensor::NoGradGuard no_grad;
  LacwmBatch b = RandomBatch(o, 2, 1);
  Tensor x = Tensor::FromVector({2, o.horizon * o.patches(), o.feature_dim}, b.noise);
  auto velocity = [&](const LacwmBatch& batch) { return wm.Velocity(batch, x).ToVector(); };
  LacwmBatch other = b;
  for (float& v : other.latents) v = -v + 0.5f;
  // Latents kept: changing them changes the prediction. Blocked keys get zero weight
  // but may change the softmax's summation order, hence a round-off tolerance.
  EXPECT_GT(MaxAbsDiff(velocity(b), velocity(other)), 1e-3f);
  // Latents dropped: they cannot be seen.
  std::fill(b.keep_latent.begin(), b.keep_latent.end(), 0.0f);
  std::fill(other.keep_latent.begin(), other.keep_latent.end(), 0.0f);
  EXPECT_LT(MaxAbsDiff(velocity(b), velocity(other)), 1e-5f);
  // Language dropped: the words cannot be seen either.
  LacwmBatch words = b;
  std::swap_ranges(words.words.begin(), words.words.begin() + o.max_words,
                   words.words.begin() + o.max_words);
  EXPECT_GT(MaxAbsDiff(velocity(b), velocity(words)), 1e-3f);
  std::fill(b.keep_language.begin(), b.keep_language.end(), 0.0f);
  std::fill(words.keep_language.begin(), words.keep_language.end(), 0.0f);
  EXPECT_LT(MaxAbsDiff(velocity(b), velocity(words)), 1e-5f);
}

TEST(LacwmModel, FirstFrameFeaturesDependOnObservationAndLanguageOnly) {
  LacwmOptions o = Tiny();
  nn::ParameterArena arena(5);
  LacwmModel wm(arena, o);
  tensor::NoGradGuard no_grad;
  LacwmBatch b = RandomBatch(o, 2, 3);
  Tensor frame = Tensor::FromVector({2, 3, o.image_size, o.image_size}, b.frame);
  Tensor h = wm.FirstFrameFeatures(frame, b.words);
  EXPECT_EQ(2, h.dim(0));
  EXPECT_EQ(o.patches(), h.dim(1));
  EXPECT_EQ(o.dim, h.dim(2));
  std::vector<int64_t> swapped = b.words;
  std::swap_ranges(swapped.begin(), swapped.begin() + o.max_words, swapped.begin() + o.max_words);
  EXPECT_GT(MaxAbsDiff(h.ToVector(), wm.FirstFrameFeatures(frame, swapped).ToVector()), 1e-3f);
  // Repeatable to float round-off: with more than one thread a reduction may add its
  // partial sums in another order (1e-6 differences were seen).
  EXPECT_LT(MaxAbsDiff(h.ToVector(), wm.FirstFrameFeatures(frame, b.words).ToVector()), 1e-5f);
}

TEST(LacwmModel, VisualEncoderIsFrozenAndTrainingLowersTheLoss) {
  LacwmOptions o = Tiny();
  nn::ParameterArena arena(11);
  LacwmModel wm(arena, o);
  const nn::ParamInfo& evis = arena.info(arena.Find("lacwm.evis.proj"));
  EXPECT_TRUE(evis.frozen);
  const std::vector<float> evis_before(arena.data() + evis.offset,
                                       arena.data() + evis.offset + evis.size);
  nn::AdamW opt(arena, {});
  LacwmBatch b = RandomBatch(o, 4, 7);
  float first = 0, last = 0;
  for (int step = 0; step < 25; ++step) {
    arena.ZeroGrad();
    tensor::Tape tape;
    LacwmLossSums l = LacwmLosses(wm.Forward(b), o);
    Tensor loss =
        tensor::Add(tensor::Scale(l.velocity, float(1.0 / l.count_velocity)),
                    tensor::Scale(l.temporal, float(o.lambda_temporal / l.count_temporal)));
    if (step == 0) first = loss.item();
    last = loss.item();
    tape.Backward(loss);
    for (size_t j = 0; j < evis.size; ++j) ASSERT_EQ(0.0f, arena.grads()[evis.offset + j]);
    opt.Step(3e-3f);
  }
  EXPECT_LT(last, 0.8f * first);
  EXPECT_EQ(evis_before,
            std::vector<float>(arena.data() + evis.offset, arena.data() + evis.offset + evis.size));
}

// The flow path of the paper's objective, checked against values computed here from the
// batch: y = E_vis(future), x_tau = (1 - tau) eps + tau y, v* = y - eps. The model's
// velocity at x_tau (Velocity) must be what Forward predicts, so a path with tau and
// 1 - tau swapped, or a target of eps - y, fails.
TEST(LacwmModel, FlowPathRunsFromNoiseAtTauZeroToTheFutureFeaturesAtTauOne) {
  LacwmOptions o = Tiny();
  nn::ParameterArena arena(7);
  LacwmModel model(arena, o);
  LacwmBatch b = RandomBatch(o, 3, 21);
  b.tau = {0.0f, 0.25f, 1.0f};
  const int64_t n = b.n, S = o.image_size, P = o.patches(), H = o.horizon, F = o.feature_dim;
  tensor::NoGradGuard no_grad;
  const std::vector<float> y =
      model.VisualFeatures(Tensor::FromVector({n * H, 3, S, S}, b.future)).ToVector();
  ASSERT_EQ(size_t(n * H * P * F), y.size());
  std::vector<float> x_tau(y.size()), v_star(y.size());
  const size_t per_sample = size_t(H * P * F);
  for (size_t i = 0; i < y.size(); ++i) {
    const float tau = b.tau[i / per_sample];
    x_tau[i] = (1.0f - tau) * b.noise[i] + tau * y[i];
    v_star[i] = y[i] - b.noise[i];
  }
  LacwmOutput out = model.Forward(b);
  const std::vector<float> got_star = out.v_star.ToVector();
  ASSERT_EQ(v_star.size(), got_star.size());
  EXPECT_LT(MaxAbsDiff(v_star, got_star), 1e-6f);
  const std::vector<float> at_x_tau =
      model.Velocity(b, Tensor::FromVector({n, H * P, F}, x_tau)).ToVector();
  EXPECT_LT(MaxAbsDiff(at_x_tau, out.v_hat.ToVector()), 1e-5f);
  // The check can fail: the velocity at the swapped path differs.
  std::vector<float> swapped(y.size());
  for (size_t i = 0; i < y.size(); ++i) {
    const float tau = b.tau[i / per_sample];
    swapped[i] = tau * b.noise[i] + (1.0f - tau) * y[i];
  }
  const std::vector<float> at_swapped =
      model.Velocity(b, Tensor::FromVector({n, H * P, F}, swapped)).ToVector();
  EXPECT_GT(MaxAbsDiff(at_swapped, out.v_hat.ToVector()), 1e-3f);
}

}  // namespace
}  // namespace wla3::models::lacwm
