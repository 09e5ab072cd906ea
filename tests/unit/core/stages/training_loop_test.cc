#include "wla3/stages/training_loop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <thread>

#include "wla3/collective/transport/inproc.h"
#include "wla3/stages/regress_stage.h"

// Options are spelled with designated initializers, the rest left at defaults on purpose.
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"

namespace wla3::stages {
namespace {

constexpr uint64_t kJob = 0x7e57;

// Two branches with known sums: sample k has counts (1, k % 2) and numerators
// (k + 1, 2k) — so the global masked losses are closed-form — and one parameter
// whose gradient is the weighted numerator sum.
class KnownSumsModel final : public DataParallelModel {
 public:
  KnownSumsModel() : arena_(3) {
    arena_.Add("w", {1}, nn::Init::Constant(1.0f));
    (void)arena_.View(0);
  }
  nn::ParameterArena& arena() override { return arena_; }
  int num_branches() const override { return 2; }
  void Forward(int64_t step, int64_t begin, int64_t end, float* counts,
               float* numerators) override {
    counts[0] = counts[1] = numerators[0] = numerators[1] = 0;
    for (int64_t k = begin; k < end; ++k) {
      counts[0] += 1.0f;
      counts[1] += static_cast<float>(k % 2);
      numerators[0] += static_cast<float>(k + 1);
      numerators[1] += (k % 2) ? static_cast<float>(2 * k) : 0.0f;
    }
    local_ = {numerators[0], numerators[1]};
  }
  void Backward(const float* weights) override {
    arena_.grads()[0] += weights[0] * local_[0] + weights[1] * local_[1];
  }

 private:
  nn::ParameterArena arena_;
  std::vector<float> local_;
};

TrainingLoopOptions FastOptions(int world, int64_t steps) {
  TrainingLoopOptions o;
  o.steps = steps;
  o.global_batch = 12;
  o.hash_every = 2;
  o.timeout_ms = 5000;
  o.learning_rate = 1e-2f;
  o.ema_rho = 0.5f;
  o.membership.initial_world = world;
  o.membership.max_world = world;
  o.membership.lease_ms = 400;
  o.membership.heartbeat_ms = 30;
  o.form_timeout_ms = 5000;
  return o;
}

template <typename MakeModel>
std::vector<std::vector<StepReport>> RunThreads(int world, TrainingLoopOptions options,
                                                MakeModel make_model,
                                                std::vector<std::vector<float>>* params,
                                                std::vector<Status>* statuses) {
  collective::InprocHub hub({.chunk_floats = 64, .depth = 4});
  std::vector<std::vector<StepReport>> reports(world);
  params->assign(world, {});
  statuses->assign(world, Status::Ok());
  std::vector<std::thread> threads;
  for (int r = 0; r < world; ++r) {
    threads.emplace_back([&, r] {
      auto transport = hub.Join(kJob, static_cast<uint16_t>(r));
      auto model = make_model();
      TrainingLoop loop(model.get(), transport.get(), options);
      auto result = loop.Run(nullptr, [&](const StepReport& s) { reports[r].push_back(s); });
      (*statuses)[r] = result.status();
      (*params)[r].assign(model->arena().data(), model->arena().data() + model->arena().size());
    });
  }
  for (auto& t : threads) t.join();
  return reports;
}

TEST(TrainingLoop, MaskedLossesAreRatiosOfGlobalSumsAndEmaFollowsThem) {
  for (int world : {1, 2, 3, 5}) {
    std::vector<std::vector<float>> params;
    std::vector<Status> statuses;
    auto reports = RunThreads(
        world, FastOptions(world, 3), [] { return std::make_unique<KnownSumsModel>(); }, &params,
        &statuses);
    // B = 12: L0 = sum(k+1)/12 = 6.5; branch 1 over odd k: sum(2k)/6 = 12.
    for (int r = 0; r < world; ++r) {
      ASSERT_TRUE(statuses[r].ok()) << statuses[r].ToString();
      ASSERT_EQ(3u, reports[r].size());
      for (const StepReport& s : reports[r]) {
        EXPECT_EQ(6.5f, s.branch_loss[0]) << "world " << world;
        EXPECT_EQ(12.0f, s.branch_loss[1]) << "world " << world;
        // The losses do not change, so the EMA stays at its first value m = L.
        EXPECT_EQ(6.5f, s.ema[0]);
        EXPECT_EQ(12.0f, s.ema[1]);
        EXPECT_EQ(world, s.world);
      }
    }
  }
}

TEST(TrainingLoop, OneTwoThreeRanksAgreeAndRanksAreBitwiseIdentical) {
  RegressOptions ro{.seed = 5, .hidden = 16, .dataset_size = 512, .global_batch = 24};
  auto make = [&] { return std::make_unique<RegressModel>(ro); };
  std::vector<std::vector<float>> single;
  std::vector<Status> st;
  auto one = RunThreads(1, FastOptions(1, 20), make, &single, &st);
  ASSERT_TRUE(st[0].ok()) << st[0].ToString();
  for (int world : {2, 3}) {
    std::vector<std::vector<float>> params;
    auto reports = RunThreads(world, FastOptions(world, 20), make, &params, &st);
    double num = 0, den = 0;
    for (size_t i = 0; i < single[0].size(); ++i) {
      num += std::pow(double(single[0][i]) - params[0][i], 2);
      den += std::pow(double(single[0][i]), 2);
    }
    EXPECT_LE(std::sqrt(num / den), 1e-5) << "world " << world;
    for (int r = 0; r < world; ++r) {
      ASSERT_TRUE(st[r].ok()) << st[r].ToString();
      EXPECT_EQ(0,
                std::memcmp(params[0].data(), params[r].data(), params[0].size() * sizeof(float)));
      for (size_t s = 0; s < reports[r].size(); ++s) {
        EXPECT_EQ(reports[0][s].ema, reports[r][s].ema);
        EXPECT_NEAR(one[0][s].ema[0], reports[r][s].ema[0], 1e-5 * one[0][s].ema[0]);
      }
    }
  }
}

TEST(TrainingLoop, NonFiniteGradientSkipsTheStepOnEveryRank) {
  RegressOptions ro{.seed = 9, .hidden = 8, .dataset_size = 256, .global_batch = 12};
  TrainingLoopOptions o = FastOptions(3, 6);
  o.inject_nan_step = 2;
  o.inject_nan_member = 2;
  std::vector<std::vector<float>> params;
  std::vector<Status> st;
  auto reports = RunThreads(
      3, o, [&] { return std::make_unique<RegressModel>(ro); }, &params, &st);
  for (int r = 0; r < 3; ++r) {
    ASSERT_TRUE(st[r].ok()) << st[r].ToString();
    for (int s = 0; s < 6; ++s)
      EXPECT_EQ(s == 2, reports[r][s].skipped) << "rank " << r << " step " << s;
    EXPECT_EQ(reports[r][1].ema, reports[r][2].ema);  // EMA unchanged by the skipped step
    EXPECT_EQ(0, std::memcmp(params[0].data(), params[r].data(), params[0].size() * sizeof(float)));
  }
}

// A model whose replicas drift apart (rank 1 perturbs its own parameter): the hash
// comparison must fail the run loudly on every rank.
class DriftingModel final : public DataParallelModel {
 public:
  explicit DriftingModel(bool drift) : arena_(1), drift_(drift) {
    arena_.Add("w", {4}, nn::Init::Constant(0.5f));
    (void)arena_.View(0);
  }
  nn::ParameterArena& arena() override { return arena_; }
  int num_branches() const override { return 1; }
  void Forward(int64_t, int64_t begin, int64_t end, float* counts, float* numerators) override {
    counts[0] = static_cast<float>(end - begin);
    numerators[0] = counts[0];
    if (drift_) arena_.data()[3] += 1e-3f;  // a replica bug: state changed outside the loop
  }
  void Backward(const float* weights) override { arena_.grads()[0] += weights[0]; }

 private:
  nn::ParameterArena arena_;
  bool drift_;
};

TEST(TrainingLoop, DivergedReplicasFailWithBothHashesNamed) {
  collective::InprocHub hub;
  std::vector<Status> st(2);
  std::vector<std::thread> threads;
  for (int r = 0; r < 2; ++r) {
    threads.emplace_back([&, r] {
      auto transport = hub.Join(kJob, static_cast<uint16_t>(r));
      DriftingModel model(r == 1);
      TrainingLoop loop(&model, transport.get(), FastOptions(2, 10));
      st[r] = loop.Run(nullptr, nullptr).status();
    });
  }
  for (auto& t : threads) t.join();
  for (int r = 0; r < 2; ++r) {
    EXPECT_EQ(Code::kCorruption, st[r].code()) << st[r].ToString();
    EXPECT_NE(std::string::npos, st[r].message().find("parameter hashes differ after step 2"))
        << st[r].message();
  }
}

TEST(TrainingLoop, SampleSeedDependsOnSeedStepAndIndex) {
  const uint64_t base = SampleSeed(1, 2, 3);
  EXPECT_EQ(base, SampleSeed(1, 2, 3));
  EXPECT_NE(base, SampleSeed(2, 2, 3));
  EXPECT_NE(base, SampleSeed(1, 3, 3));
  EXPECT_NE(base, SampleSeed(1, 2, 4));
}

}  // namespace
}  // namespace wla3::stages
