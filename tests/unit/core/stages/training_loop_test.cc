#include "wla3/stages/training_loop.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "wla3/collective/transport/inproc.h"
#include "wla3/dds/participant.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/stages/regress_stage.h"
#include "wla3/stages/stage_training.h"
#include "wla3/testing/support.h"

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

// 3 ranks, 6 steps of `o`, a NaN injected into member 2's gradient at step 2: every rank
// skips that step, the EMA does not move, and the ranks end bitwise equal.
void ExpectANanStepSkippedOnEveryRank(TrainingLoopOptions o) {
  RegressOptions ro{.seed = 9, .hidden = 8, .dataset_size = 256, .global_batch = 12};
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

TEST(TrainingLoop, NonFiniteGradientSkipsTheStepOnEveryRank) {
  ExpectANanStepSkippedOnEveryRank(FastOptions(3, 6));
}

// Divergence: max_skipped_steps skipped steps in a row are tolerated, one more fails the
// run on every rank with the steps named; so does a run that never updated the model.
TEST(TrainingLoop, MoreSkippedStepsInARowThanAllowedFailTheRunAsDiverged) {
  RegressOptions ro{.seed = 9, .hidden = 8, .dataset_size = 256, .global_batch = 12};
  auto make = [&] { return std::make_unique<RegressModel>(ro); };
  TrainingLoopOptions o = FastOptions(2, 8);
  o.max_skipped_steps = 2;
  o.inject_nan_step = 1;
  o.inject_nan_member = 1;
  std::vector<std::vector<float>> params;
  std::vector<Status> st;
  o.inject_nan_count = 2;  // steps 1 and 2: tolerated
  auto reports = RunThreads(2, o, make, &params, &st);
  for (int r = 0; r < 2; ++r) {
    ASSERT_TRUE(st[r].ok()) << st[r].ToString();
    EXPECT_TRUE(reports[r][1].skipped && reports[r][2].skipped && !reports[r][3].skipped);
  }
  o.inject_nan_count = 3;  // steps 1..3: one too many
  RunThreads(2, o, make, &params, &st);
  for (int r = 0; r < 2; ++r) {
    EXPECT_EQ(Code::kOutOfRange, st[r].code()) << st[r].ToString();
    EXPECT_NE(st[r].message().find("steps 1..3 (3 in a row)"), std::string::npos)
        << st[r].ToString();
  }
  o = FastOptions(2, 3);  // within the allowance, but no step ever updated the model
  o.inject_nan_step = 0;
  o.inject_nan_count = 3;
  o.inject_nan_member = 0;
  RunThreads(2, o, make, &params, &st);
  for (int r = 0; r < 2; ++r) {
    EXPECT_EQ(Code::kOutOfRange, st[r].code()) << st[r].ToString();
    EXPECT_NE(st[r].message().find("every one of its 3 steps"), std::string::npos)
        << st[r].ToString();
  }
  o.max_skipped_steps = -1;
  EXPECT_FALSE(o.Validate().ok());
}

// Three branches with closed-form global losses at step s (B = 4, samples k = 0..3):
//   b0: every sample, numerator s+1 each       -> L0 = s + 1
//   b1: every sample, numerator 2(s+1) each    -> L1 = 2(s + 1)
//   b2: odd k only, numerator 3 (step 0) or 5 (step 2) each; no targets at step 1
// It records the weights the loop hands to Backward and its share of the objective
// sum_b w_b N_b (the ranks' shares add up to the global L).
class ThreeBranchModel final : public DataParallelModel {
 public:
  ThreeBranchModel() : arena_(4) {
    arena_.Add("w", {1}, nn::Init::Constant(1.0f));
    (void)arena_.View(0);
  }
  nn::ParameterArena& arena() override { return arena_; }
  int num_branches() const override { return 3; }
  void Forward(int64_t step, int64_t begin, int64_t end, float* counts,
               float* numerators) override {
    for (int b = 0; b < 3; ++b) counts[b] = numerators[b] = 0.0f;
    for (int64_t k = begin; k < end; ++k) {
      counts[0] += 1.0f;
      numerators[0] += static_cast<float>(step + 1);
      counts[1] += 1.0f;
      numerators[1] += static_cast<float>(2 * (step + 1));
      if (step != 1 && k % 2 == 1) {
        counts[2] += 1.0f;
        numerators[2] += step == 0 ? 3.0f : 5.0f;
      }
    }
    local_.assign(numerators, numerators + 3);
  }
  void Backward(const float* weights) override {
    weights_.emplace_back(weights, weights + 3);
    float objective = 0.0f;
    for (int b = 0; b < 3; ++b) objective += weights[b] * local_[b];
    objectives_.push_back(objective);
    arena_.grads()[0] += objective;
  }
  const std::vector<std::vector<float>>& weights() const { return weights_; }
  const std::vector<float>& objectives() const { return objectives_; }

 private:
  nn::ParameterArena arena_;
  std::vector<float> local_;
  std::vector<std::vector<float>> weights_;
  std::vector<float> objectives_;
};

TEST(TrainingLoop, OnlyTheBranchesMarkedNormalisedAreDividedByTheirEma) {
  for (int world : {1, 2}) {
    SCOPED_TRACE("world " + std::to_string(world));
    TrainingLoopOptions o = FastOptions(world, 3);
    o.global_batch = 4;
    o.ema_rho = 0.5f;
    o.branch_weights = {1.0f, 0.5f, 2.0f};
    o.branch_normalise = {true, false, true};  // b1 enters plain, like gpm_mid's L_sem
    collective::InprocHub hub({.chunk_floats = 64, .depth = 4});
    std::vector<std::unique_ptr<ThreeBranchModel>> models;
    for (int r = 0; r < world; ++r) models.push_back(std::make_unique<ThreeBranchModel>());
    std::vector<std::vector<StepReport>> reports(world);
    std::vector<Status> st(world);
    std::vector<std::thread> threads;
    for (int r = 0; r < world; ++r) {
      threads.emplace_back([&, r] {
        auto transport = hub.Join(kJob, static_cast<uint16_t>(r));
        TrainingLoop loop(models[r].get(), transport.get(), o);
        st[r] = loop.Run(nullptr, [&](const StepReport& s) { reports[r].push_back(s); }).status();
      });
    }
    for (auto& t : threads) t.join();
    // By hand, m_b <- 0.5 m_b + 0.5 L_b (first value L_b; unchanged without targets):
    //   step 0: L = (1, 2, 3)    m = (1, 2, 3)        w = (1/4, 0.5/4, 2/(2*3))
    //   step 1: L = (2, 4, -)    m = (1.5, 3, 3)      w = (1/(4*1.5), 0.5/4, 0)
    //   step 2: L = (3, 6, 5)    m = (2.25, 4.5, 4)   w = (1/(4*2.25), 0.5/4, 2/(2*4))
    // w_b = lambda_b / (D_b m_b), or lambda_b / D_b for the plain b1; the objective
    // L = 1 L0/m0 + 0.5 L1 + 2 L2/m2 = 4, 2/1.5 + 2 = 10/3, 3/2.25 + 3 + 2.5 = 41/6.
    const float want_loss[3][3] = {{1, 2, 3}, {2, 4, NAN}, {3, 6, 5}};
    const float want_ema[3][3] = {{1, 2, 3}, {1.5f, 3, 3}, {2.25f, 4.5f, 4}};
    const float want_w[3][3] = {
        {0.25f, 0.125f, 1.0f / 3}, {1.0f / 6, 0.125f, 0.0f}, {1.0f / 9, 0.125f, 0.25f}};
    const float want_objective[3] = {4.0f, 10.0f / 3, 41.0f / 6};
    for (int r = 0; r < world; ++r) ASSERT_TRUE(st[r].ok()) << st[r].ToString();
    for (int s = 0; s < 3; ++s) {
      float objective = 0.0f;
      for (int r = 0; r < world; ++r) {
        ASSERT_EQ(3u, reports[r].size());
        ASSERT_EQ(3u, models[r]->weights().size());
        objective += models[r]->objectives()[s];
        for (int b = 0; b < 3; ++b) {
          SCOPED_TRACE("rank " + std::to_string(r) + " step " + std::to_string(s) + " branch " +
                       std::to_string(b));
          if (std::isnan(want_loss[s][b])) {
            EXPECT_TRUE(std::isnan(reports[r][s].branch_loss[b]));
          } else {
            EXPECT_EQ(want_loss[s][b], reports[r][s].branch_loss[b]);
          }
          EXPECT_EQ(want_ema[s][b], reports[r][s].ema[b]);  // reported for every branch
          EXPECT_FLOAT_EQ(want_w[s][b], models[r]->weights()[s][b]);
        }
      }
      EXPECT_FLOAT_EQ(want_objective[s], objective) << "step " << s;
    }
  }
}

TEST(TrainingLoop, BranchOptionsOfTheWrongLengthFailTheRunWithTheCounts) {
  collective::InprocHub hub;
  auto transport = hub.Join(kJob, 0);
  KnownSumsModel model;
  TrainingLoopOptions o = FastOptions(1, 2);
  o.branch_normalise = {true, false, true};
  TrainingLoop loop(&model, transport.get(), o);
  const Status s = loop.Run(nullptr, nullptr).status();
  EXPECT_EQ(Code::kInvalidArgument, s.code());
  EXPECT_NE(std::string::npos,
            s.message().find("the model has 2 branches, but 2 branch_weights and 3 "
                             "branch_normalise were given"))
      << s.message();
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

// Overlapped exchange (TrainingLoopOptions::overlap): buckets of 40 floats, so the
// regress MLP's parameters span many buckets and several cross bucket boundaries.
TrainingLoopOptions OverlapOptions(int world, int64_t steps, ExchangeOverlap overlap,
                                   collective::AllreduceAlgorithm algorithm) {
  TrainingLoopOptions o = FastOptions(world, steps);
  o.overlap = overlap;
  o.algorithm = algorithm;
  o.bucket_floats = 40;
  return o;
}

TEST(TrainingLoopOverlap, GivesTheSameBitsAsExchangingAfterBackward) {
  RegressOptions ro{.seed = 5, .hidden = 16, .dataset_size = 512, .global_batch = 24};
  auto make = [&] { return std::make_unique<RegressModel>(ro); };
  for (auto algorithm :
       {collective::AllreduceAlgorithm::kPublishAll, collective::AllreduceAlgorithm::kRing}) {
    for (int world : {2, 3}) {
      SCOPED_TRACE("world " + std::to_string(world) +
                   (algorithm == collective::AllreduceAlgorithm::kRing ? " ring" : " publish-all"));
      std::vector<std::vector<float>> off_params, on_params;
      std::vector<Status> st;
      auto off = RunThreads(world, OverlapOptions(world, 12, ExchangeOverlap::kOff, algorithm),
                            make, &off_params, &st);
      for (const Status& s : st) ASSERT_TRUE(s.ok()) << s.ToString();
      auto on = RunThreads(world, OverlapOptions(world, 12, ExchangeOverlap::kOn, algorithm), make,
                           &on_params, &st);
      for (const Status& s : st) ASSERT_TRUE(s.ok()) << s.ToString();
      ASSERT_GT(RegressModel(ro).arena().size(), size_t{10 * 40});
      for (int r = 0; r < world; ++r) {
        EXPECT_EQ(0, std::memcmp(off_params[0].data(), on_params[r].data(),
                                 off_params[0].size() * sizeof(float)))
            << "rank " << r;
        ASSERT_EQ(12u, on[r].size());
        for (size_t s = 0; s < on[r].size(); ++s) {
          EXPECT_TRUE(on[r][s].overlapped);
          EXPECT_FALSE(off[r][s].overlapped);
          EXPECT_EQ(off[0][s].ema, on[r][s].ema) << "step " << s;
          EXPECT_EQ(off[0][s].param_hash, on[r][s].param_hash) << "step " << s;
        }
      }
    }
  }
}

// The timeline (TrainingLoopOptions::trace): per rank and step, forward, loss sync,
// backward, the wait for the exchange and the optimiser in order on the loop's track,
// and each bucket's exchange on its own track within the step's exchange window; written
// as Chrome trace events.
TEST(TrainingLoopTrace, RecordsEveryPhaseAndBucketOfTheTracedStepsAsChromeTraceEvents) {
  constexpr int kWorld = 2;
  RegressOptions ro{.seed = 5, .hidden = 16, .dataset_size = 512, .global_batch = 24};
  const size_t buckets = (RegressModel(ro).arena().size() + 39) / 40;
  ASSERT_GE(buckets, 10u);
  collective::InprocHub hub({.chunk_floats = 64, .depth = 4});
  std::vector<std::unique_ptr<StepTrace>> traces;
  for (int r = 0; r < kWorld; ++r) traces.push_back(std::make_unique<StepTrace>(1, 3));
  std::vector<std::thread> threads;
  std::vector<Status> st(kWorld);
  for (int r = 0; r < kWorld; ++r) {
    threads.emplace_back([&, r] {
      TrainingLoopOptions o =
          OverlapOptions(kWorld, 6, ExchangeOverlap::kOn, collective::AllreduceAlgorithm::kRing);
      o.trace = traces[r].get();
      auto transport = hub.Join(kJob, static_cast<uint16_t>(r));
      RegressModel model(ro);
      TrainingLoop loop(&model, transport.get(), o);
      st[r] = loop.Run(nullptr, nullptr).status();
    });
  }
  for (auto& t : threads) t.join();
  testing::TempDir dir;
  for (int r = 0; r < kWorld; ++r) {
    ASSERT_TRUE(st[r].ok()) << st[r].ToString();
    // Steps 1..3 only: five phases and every bucket each.
    EXPECT_EQ(traces[r]->size(), 3 * (5 + buckets)) << "rank " << r;
    const std::string path = dir.File("trace-" + std::to_string(r) + ".json");
    ASSERT_TRUE(traces[r]->Write(path, r).ok());
    std::ifstream in(path);
    const nlohmann::json t = nlohmann::json::parse(in);
    std::map<int64_t, std::map<std::string, std::pair<double, double>>> loop_spans;
    std::map<int64_t, std::vector<std::pair<double, double>>> bucket_spans;
    int names = 0;
    for (const auto& e : t["traceEvents"]) {
      EXPECT_EQ(e["pid"], r);
      if (e["ph"] == "M") {
        ++names;
        continue;
      }
      ASSERT_EQ(e["ph"], "X");
      const double b = e["ts"].get<double>(), d = e["dur"].get<double>();
      EXPECT_GE(d, 0.0);
      const int64_t step = e["args"]["step"].get<int64_t>();
      EXPECT_TRUE(step >= 1 && step <= 3) << step;
      if (e["tid"] == 0) {
        loop_spans[step][e["name"].get<std::string>()] = {b, b + d};
      } else {
        EXPECT_EQ(e["tid"], 1);
        EXPECT_EQ(e["name"].get<std::string>().rfind("bucket ", 0), 0u) << e.dump();
        bucket_spans[step].push_back({b, b + d});
      }
    }
    EXPECT_EQ(names, 3);  // the process and its two tracks
    ASSERT_EQ(loop_spans.size(), 3u);
    for (auto& [step, phases] : loop_spans) {
      const char* order[] = {"forward", "loss sync", "backward", "exchange wait", "optimizer"};
      for (size_t i = 0; i < 5; ++i) ASSERT_TRUE(phases.count(order[i])) << order[i];
      for (size_t i = 0; i + 1 < 5; ++i)
        // 1 us: ts is a wall-clock microsecond count, parsed as a double.
        EXPECT_LE(phases[order[i]].second, phases[order[i + 1]].first + 1.0)
            << order[i] << " before " << order[i + 1] << " at step " << step;
      // Every bucket is exchanged after the exchange started (the loss sync ended) and
      // before the loop stopped waiting for it.
      ASSERT_EQ(bucket_spans[step].size(), buckets);
      for (const auto& [b, e] : bucket_spans[step]) {
        EXPECT_GE(b + 1.0, phases["loss sync"].second);
        EXPECT_LE(e, phases["exchange wait"].second + 1.0);
      }
    }
  }
}

TEST(TrainingLoopOverlap, AModelThatWritesGradientsWithoutATapeIsExchangedAfterBackward) {
  // KnownSumsModel writes its gradient directly: nothing is reported during Backward,
  // and the loop marks everything final when Backward returns.
  std::vector<std::vector<float>> off_params, on_params;
  std::vector<Status> st;
  auto make = [] { return std::make_unique<KnownSumsModel>(); };
  RunThreads(3, OverlapOptions(3, 4, ExchangeOverlap::kOff, collective::AllreduceAlgorithm::kAuto),
             make, &off_params, &st);
  for (const Status& s : st) ASSERT_TRUE(s.ok()) << s.ToString();
  RunThreads(3, OverlapOptions(3, 4, ExchangeOverlap::kOn, collective::AllreduceAlgorithm::kAuto),
             make, &on_params, &st);
  for (const Status& s : st) ASSERT_TRUE(s.ok()) << s.ToString();
  for (int r = 0; r < 3; ++r) EXPECT_EQ(off_params[0], on_params[r]);
}

TEST(TrainingLoopOverlap, NonFiniteGradientSkipsTheStepOnEveryRank) {
  ExpectANanStepSkippedOnEveryRank(
      OverlapOptions(3, 6, ExchangeOverlap::kOn, collective::AllreduceAlgorithm::kAuto));
}

// The regress model, with member `victim` killed (InprocHub::Kill) right after its
// backward pass of `step`, while its buckets are in flight.
class KilledAfterBackward final : public DataParallelModel {
 public:
  KilledAfterBackward(const RegressOptions& ro, collective::InprocHub* hub, uint16_t member,
                      uint16_t victim, int64_t step)
      : inner_(ro), hub_(hub), member_(member), victim_(victim), kill_step_(step) {}
  nn::ParameterArena& arena() override { return inner_.arena(); }
  int num_branches() const override { return inner_.num_branches(); }
  void Forward(int64_t step, int64_t begin, int64_t end, float* counts,
               float* numerators) override {
    step_ = step;
    inner_.Forward(step, begin, end, counts, numerators);
  }
  void Backward(const float* weights) override {
    inner_.Backward(weights);
    if (member_ == victim_ && step_ == kill_step_) hub_->Kill(member_);
  }

 private:
  RegressModel inner_;
  collective::InprocHub* hub_;
  uint16_t member_, victim_;
  int64_t kill_step_, step_ = -1;
};

TEST(TrainingLoopOverlap, AMemberLostDuringTheExchangeRollsTheOthersBackAndTheyGoOn) {
  RegressOptions ro{.seed = 3, .hidden = 16, .dataset_size = 512, .global_batch = 24};
  const int64_t steps = 10;
  std::vector<std::vector<float>> single;
  std::vector<Status> st;
  RunThreads(
      1, FastOptions(1, steps), [&] { return std::make_unique<RegressModel>(ro); }, &single, &st);
  ASSERT_TRUE(st[0].ok()) << st[0].ToString();

  collective::InprocHub hub({.chunk_floats = 64, .depth = 4});
  TrainingLoopOptions o =
      OverlapOptions(3, steps, ExchangeOverlap::kOn, collective::AllreduceAlgorithm::kAuto);
  o.membership.min_world = 2;
  o.timeout_ms = 3000;
  std::vector<Status> statuses(3);
  std::vector<std::vector<float>> params(3);
  std::vector<std::vector<StepReport>> reports(3);
  std::vector<int64_t> run_ms(3);
  std::vector<std::thread> threads;
  for (int r = 0; r < 3; ++r) {
    threads.emplace_back([&, r] {
      auto transport = hub.Join(kJob, static_cast<uint16_t>(r));
      KilledAfterBackward model(ro, &hub, static_cast<uint16_t>(r), 2, 4);
      TrainingLoop loop(&model, transport.get(), o);
      const int64_t t0 = MonotonicNanos();
      auto result = loop.Run(nullptr, [&](const StepReport& s) { reports[r].push_back(s); });
      run_ms[r] = (MonotonicNanos() - t0) / 1000000;
      statuses[r] = result.status();
      params[r].assign(model.arena().data(), model.arena().data() + model.arena().size());
    });
  }
  for (auto& t : threads) t.join();
  EXPECT_FALSE(statuses[2].ok());  // killed: it cannot finish
  for (int r = 0; r < 2; ++r) {
    ASSERT_TRUE(statuses[r].ok()) << "rank " << r << ": " << statuses[r].ToString();
    ASSERT_FALSE(reports[r].empty());
    EXPECT_EQ(2, reports[r].back().world);
    EXPECT_EQ(steps - 1, reports[r].back().step);
    EXPECT_LT(run_ms[r], 20000) << "bounded: no hang";
  }
  EXPECT_EQ(0, std::memcmp(params[0].data(), params[1].data(), params[0].size() * sizeof(float)));
  // Rolled back to the last commit and replayed the same batches on two ranks.
  double num = 0, den = 0;
  for (size_t i = 0; i < single[0].size(); ++i) {
    num += std::pow(double(single[0][i]) - params[0][i], 2);
    den += std::pow(double(single[0][i]), 2);
  }
  EXPECT_LE(std::sqrt(num / den), 1e-5);
}

TEST(TrainingLoop, SampleSeedDependsOnSeedStepAndIndex) {
  const uint64_t base = SampleSeed(1, 2, 3);
  EXPECT_EQ(base, SampleSeed(1, 2, 3));
  EXPECT_NE(base, SampleSeed(2, 2, 3));
  EXPECT_NE(base, SampleSeed(1, 3, 3));
  EXPECT_NE(base, SampleSeed(1, 2, 4));
}

// ---- Resumption: parameters + optimizer() + state() are all a checkpoint needs ----

std::string TempPath(const std::string& name) {
  const std::filesystem::path d =
      std::filesystem::temp_directory_path() / ("wla3-loop-test-" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return (d / name).string();
}

TrainingLoopOptions ResumeOptions(int world, int64_t steps) {
  TrainingLoopOptions o = FastOptions(world, steps);
  o.hash_every = 3;
  o.adamw.max_grad_norm = 1.0f;  // as the stages train (stage_training.cc)
  return o;
}

// Runs `world` ranks of RegressModel(ro) to `steps`; before Run, `prepare(rank, model,
// loop)` may load a checkpoint and Resume; `on_step` sees every step with its loop.
struct RankRun {
  Status status;
  std::vector<float> params, m, v;
  int64_t adam_step = 0;
  TrainingLoopState state;
};
template <typename Prepare, typename OnStep>
std::vector<RankRun> RunRegress(int world, const RegressOptions& ro, TrainingLoopOptions o,
                                Prepare prepare, OnStep on_step) {
  collective::InprocHub hub({.chunk_floats = 256, .depth = 4});
  std::vector<RankRun> out(world);
  std::vector<std::thread> threads;
  for (int r = 0; r < world; ++r) {
    threads.emplace_back([&, r] {
      auto transport = hub.Join(kJob, static_cast<uint16_t>(r));
      RegressModel model(ro);
      TrainingLoop loop(&model, transport.get(), o);
      out[r].status = prepare(r, model, loop);
      if (out[r].status.ok()) {
        out[r].status =
            loop.Run(nullptr, [&](const StepReport& s) { on_step(r, s, model, loop); }).status();
      }
      const nn::ParameterArena& a = model.arena();
      out[r].params.assign(a.data(), a.data() + a.size());
      out[r].m = loop.optimizer().m();
      out[r].v = loop.optimizer().v();
      out[r].adam_step = loop.optimizer().step();
      out[r].state = loop.state();
    });
  }
  for (auto& t : threads) t.join();
  return out;
}

// What the exact checkpoints of stage_training.cc hold.
Status SaveLoop(const std::string& path, RegressModel& model, const TrainingLoop& loop) {
  nn::TrainingState st;
  st.step = loop.state().step;
  st.data_cursor = loop.state().Encode();
  return nn::SaveCheckpoint(path, "regress-test", model.arena(), st,
                            {.optimizer = &loop.optimizer()});
}

Status LoadLoop(const std::string& path, RegressModel& model, TrainingLoop& loop, bool optimiser,
                bool loop_state) {
  nn::TrainingState st;
  nn::LoadTargets targets;
  if (optimiser) targets.optimizer = &loop.optimizer();
  WLA3_RETURN_IF_ERROR(nn::LoadCheckpoint(path, "regress-test", model.arena(), &st, targets));
  TrainingLoopState ls;
  ls.step = st.step;
  if (loop_state) {
    WLA3_ASSIGN_OR_RETURN(ls, TrainingLoopState::Decode(st.data_cursor));
  }
  return loop.Resume(ls);
}

TEST(TrainingLoopResume, HalfThenResumeEqualsTheUninterruptedRunBitwise) {
  const RegressOptions ro{.seed = 21, .hidden = 16, .dataset_size = 512, .global_batch = 24};
  constexpr int64_t kSteps = 12, kHalf = 6;
  for (int world : {1, 2}) {
    SCOPED_TRACE("world " + std::to_string(world));
    auto none = [](int, RegressModel&, TrainingLoop&) { return Status::Ok(); };
    auto ignore = [](int, const StepReport&, RegressModel&, TrainingLoop&) {};
    const std::vector<RankRun> straight =
        RunRegress(world, ro, ResumeOptions(world, kSteps), none, ignore);
    // First half, checkpointed by rank 0 after step kHalf (as the stage does from on_step).
    const std::string path = TempPath("half-w" + std::to_string(world) + ".ckpt");
    Status saved = Status::Internal("no checkpoint written");
    RunRegress(world, ro, ResumeOptions(world, kHalf), none,
               [&](int r, const StepReport& s, RegressModel& m, TrainingLoop& loop) {
                 if (r == 0 && s.step + 1 == kHalf) saved = SaveLoop(path, m, loop);
               });
    ASSERT_TRUE(saved.ok()) << saved.ToString();
    // Second half: fresh processes' worth of state, everything from the checkpoint.
    const std::vector<RankRun> resumed = RunRegress(
        world, ro, ResumeOptions(world, kSteps),
        [&](int, RegressModel& m, TrainingLoop& loop) {
          return LoadLoop(path, m, loop, true, true);
        },
        ignore);
    for (int r = 0; r < world; ++r) {
      ASSERT_TRUE(straight[r].status.ok()) << straight[r].status.ToString();
      ASSERT_TRUE(resumed[r].status.ok()) << resumed[r].status.ToString();
      EXPECT_EQ(kSteps, resumed[r].state.step);
      EXPECT_EQ(straight[r].adam_step, resumed[r].adam_step);
      EXPECT_EQ(straight[r].state.ema, resumed[r].state.ema);
      EXPECT_EQ(0, std::memcmp(straight[r].params.data(), resumed[r].params.data(),
                               straight[r].params.size() * sizeof(float)))
          << "rank " << r << ": parameters differ from the uninterrupted run";
      EXPECT_EQ(0, std::memcmp(straight[r].m.data(), resumed[r].m.data(),
                               straight[r].m.size() * sizeof(float)));
      EXPECT_EQ(0, std::memcmp(straight[r].v.data(), resumed[r].v.data(),
                               straight[r].v.size() * sizeof(float)));
    }
    // The same checkpoint without the optimiser or the loop state does diverge: the
    // comparison above would catch either one missing.
    for (bool optimiser : {false, true}) {
      const std::vector<RankRun> partial = RunRegress(
          world, ro, ResumeOptions(world, kSteps),
          [&](int, RegressModel& m, TrainingLoop& loop) {
            return LoadLoop(path, m, loop, optimiser, !optimiser);
          },
          ignore);
      ASSERT_TRUE(partial[0].status.ok()) << partial[0].status.ToString();
      EXPECT_NE(0, std::memcmp(straight[0].params.data(), partial[0].params.data(),
                               straight[0].params.size() * sizeof(float)))
          << (optimiser ? "without the loss EMA" : "without the AdamW moments");
    }
    std::error_code ec;
    std::filesystem::remove(path, ec);
    std::filesystem::remove(std::filesystem::path(path).parent_path(), ec);  // if empty
  }
}

TEST(TrainingLoopSchedule, CosineWarmsUpAnnealsAndIsAppliedAtEveryStep) {
  TrainingLoopOptions o = ResumeOptions(1, 10);
  o.learning_rate = 4e-3f;
  EXPECT_EQ(o.LearningRateAt(0), 4e-3f);  // constant
  EXPECT_EQ(o.LearningRateAt(9), 4e-3f);
  o.schedule = LearningRateSchedule::kCosine;
  o.warmup_steps = 2;
  o.min_learning_rate = 1e-4f;
  ASSERT_TRUE(o.Validate().ok());
  EXPECT_FLOAT_EQ(o.LearningRateAt(0), 2e-3f);  // warm-up: 1/2, 2/2 of the peak
  EXPECT_FLOAT_EQ(o.LearningRateAt(1), 4e-3f);
  EXPECT_FLOAT_EQ(o.LearningRateAt(2), 4e-3f);  // cosine starts at the peak
  // Halfway through the 8 cosine steps: the mean of peak and floor.
  EXPECT_FLOAT_EQ(o.LearningRateAt(6), 0.5f * (4e-3f + 1e-4f));
  for (int64_t s = 3; s < 10; ++s) EXPECT_LT(o.LearningRateAt(s), o.LearningRateAt(s - 1));
  EXPECT_GT(o.LearningRateAt(9), 1e-4f);
  // Every step reports the rate of its own update.
  const RegressOptions ro{.seed = 5, .hidden = 8, .dataset_size = 128, .global_batch = 8};
  std::vector<float> reported;
  auto none = [](int, RegressModel&, TrainingLoop&) { return Status::Ok(); };
  const std::vector<RankRun> cosine =
      RunRegress(1, ro, o, none, [&](int, const StepReport& s, RegressModel&, TrainingLoop&) {
        reported.push_back(s.learning_rate);
      });
  ASSERT_TRUE(cosine[0].status.ok()) << cosine[0].status.ToString();
  ASSERT_EQ(reported.size(), 10u);
  for (int64_t s = 0; s < 10; ++s) EXPECT_EQ(reported[static_cast<size_t>(s)], o.LearningRateAt(s));
  // And the optimiser used it: the same run at the constant peak ends elsewhere.
  TrainingLoopOptions flat = o;
  flat.schedule = LearningRateSchedule::kConstant;
  const std::vector<RankRun> constant =
      RunRegress(1, ro, flat, none, [](int, const StepReport&, RegressModel&, TrainingLoop&) {});
  ASSERT_TRUE(constant[0].status.ok());
  EXPECT_NE(0, std::memcmp(cosine[0].params.data(), constant[0].params.data(),
                           cosine[0].params.size() * sizeof(float)));
}

TEST(TrainingLoopSchedule, RefusesAWarmUpPastTheLastStepOrAFloorAboveThePeak) {
  TrainingLoopOptions o = ResumeOptions(1, 10);
  o.schedule = LearningRateSchedule::kCosine;
  o.warmup_steps = 10;
  EXPECT_NE(o.Validate().ToString().find("warmup_steps 10"), std::string::npos)
      << o.Validate().ToString();
  o.warmup_steps = 0;
  o.min_learning_rate = 2 * o.learning_rate;
  EXPECT_NE(o.Validate().ToString().find("min_learning_rate"), std::string::npos);
  o.min_learning_rate = 0;
  EXPECT_TRUE(o.Validate().ok());
  EXPECT_EQ(ParseLearningRateSchedule("cosine"), LearningRateSchedule::kCosine);
  EXPECT_EQ(ParseLearningRateSchedule("constant"), LearningRateSchedule::kConstant);
}

// The rate is a function of the step alone, so a resumed attempt continues the schedule:
// half, checkpoint, resume equals the uninterrupted cosine run bit for bit.
TEST(TrainingLoopSchedule, AResumedCosineRunEqualsTheUninterruptedOneBitwise) {
  const RegressOptions ro{.seed = 23, .hidden = 16, .dataset_size = 512, .global_batch = 24};
  constexpr int64_t kSteps = 12, kHalf = 5;
  auto cosine = [](int64_t steps) {
    TrainingLoopOptions o = ResumeOptions(1, steps);
    o.schedule = LearningRateSchedule::kCosine;
    o.warmup_steps = 3;
    o.min_learning_rate = 1e-5f;
    return o;
  };
  auto none = [](int, RegressModel&, TrainingLoop&) { return Status::Ok(); };
  auto ignore = [](int, const StepReport&, RegressModel&, TrainingLoop&) {};
  const std::vector<RankRun> straight = RunRegress(1, ro, cosine(kSteps), none, ignore);
  const std::string path = TempPath("cosine-half.ckpt");
  Status saved = Status::Internal("no checkpoint written");
  // The first attempt runs the full-length schedule and is cut after kHalf steps.
  TrainingLoopOptions first = cosine(kSteps);
  RunRegress(1, ro, first, none,
             [&](int, const StepReport& s, RegressModel& m, TrainingLoop& loop) {
               if (s.step + 1 == kHalf) saved = SaveLoop(path, m, loop);
             });
  ASSERT_TRUE(saved.ok()) << saved.ToString();
  const std::vector<RankRun> resumed = RunRegress(
      1, ro, cosine(kSteps),
      [&](int, RegressModel& m, TrainingLoop& loop) { return LoadLoop(path, m, loop, true, true); },
      ignore);
  ASSERT_TRUE(straight[0].status.ok() && resumed[0].status.ok());
  EXPECT_EQ(0, std::memcmp(straight[0].params.data(), resumed[0].params.data(),
                           straight[0].params.size() * sizeof(float)));
  std::error_code ec;
  std::filesystem::remove(path, ec);
}

TEST(TrainingLoopState, EncodesEveryBitAndRefusesMalformedText) {
  TrainingLoopState s;
  s.step = 40;
  s.skipped_steps = 1;
  s.ema = {1.5f, 0.125f, std::nextafter(3.0f, 4.0f)};
  s.ema_valid = {true, false, true};
  const std::string text = s.Encode();
  EXPECT_EQ(0u, text.find("wla3.loop/1 step=40 skipped=1 ema=0x1.8p+0,0x1p-3,")) << text;
  Expected<TrainingLoopState> d = TrainingLoopState::Decode(text);
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  EXPECT_EQ(40, d->step);
  EXPECT_EQ(1, d->skipped_steps);
  EXPECT_EQ(s.ema, d->ema);  // exact, the last value one ulp above 3
  EXPECT_EQ(s.ema_valid, d->ema_valid);
  EXPECT_TRUE(TrainingLoopState::Decode(TrainingLoopState{}.Encode()).ok());
  for (const auto& [bad, why] : std::vector<std::pair<std::string, std::string>>{
           {"wla3.loop/2 step=1 skipped=0 ema= valid=", "this build reads wla3.loop/1"},
           {"", "version \"\""},
           {"wla3.loop/1 skipped=0 ema= valid=", "no step= field"},
           {"wla3.loop/1 step=-3 skipped=0 ema= valid=", "step=-3 is not a count"},
           {"wla3.loop/1 step=3 skipped=0 ema=1,2 valid=1", "2 ema values but 1 valid flags"},
           {"wla3.loop/1 step=3 skipped=0 ema=x valid=1", "ema value 0 \"x\" is not a number"},
           {"wla3.loop/1 step=3 skipped=0 ema=1 valid=2", "valid flag 0 \"2\" is not 0 or 1"}}) {
    Expected<TrainingLoopState> e = TrainingLoopState::Decode(bad);
    ASSERT_FALSE(e.ok()) << bad;
    EXPECT_EQ(Code::kInvalidArgument, e.status().code());
    EXPECT_NE(std::string::npos, e.status().message().find(why)) << e.status().message();
  }
}

TEST(TrainingLoopResume, RefusesAStateThatDoesNotFit) {
  collective::InprocHub hub;
  auto transport = hub.Join(kJob, 0);
  KnownSumsModel model;
  TrainingLoop loop(&model, transport.get(), FastOptions(1, 4));
  TrainingLoopState s;
  s.step = 5;
  EXPECT_NE(std::string::npos, loop.Resume(s).message().find("step 5 is outside [0, 4]"));
  s.step = 2;
  s.skipped_steps = 3;
  EXPECT_NE(std::string::npos, loop.Resume(s).message().find("skipped_steps 3"));
  s.skipped_steps = 0;
  s.ema = {1.0f};
  s.ema_valid = {true};
  EXPECT_NE(std::string::npos,
            loop.Resume(s).message().find("1 ema values and 1 valid flags for a model of 2"));
  s.ema = {1.0f, 2.0f};
  s.ema_valid = {true, false};
  ASSERT_TRUE(loop.Resume(s).ok());
  EXPECT_EQ(2, loop.state().step);
  std::vector<StepReport> reports;
  ASSERT_TRUE(loop.Run(nullptr, [&](const StepReport& r) { reports.push_back(r); }).ok());
  ASSERT_EQ(2u, reports.size());  // steps 2 and 3 of 4
  EXPECT_EQ(2, reports[0].step);
  // Branch 0 continues its EMA from 1 (rho 0.5, L = 6.5); branch 1 starts at its L.
  EXPECT_EQ(0.5f * 1.0f + 0.5f * 6.5f, reports[0].ema[0]);
  EXPECT_EQ(12.0f, reports[0].ema[1]);
  EXPECT_EQ(Code::kFailedPrecondition, loop.Resume(s).code());
}

// RunStageTraining's exact checkpoints, end to end: an attempt cancelled after its
// step-6 checkpoint, resumed by a new attempt from that file, ends with the parameters
// of an uninterrupted attempt, bit for bit. Over the real stage transport (shared
// memory, presence on a private DDS domain), as a one-worker stage runs.
class RecordingReporter final : public Reporter {
 public:
  explicit RecordingReporter(CancellationToken* cancel_at_checkpoint, int64_t step)
      : cancel_(cancel_at_checkpoint), cancel_step_(step) {}
  void Progress(int64_t, int64_t, const Metrics&) override {}
  void Log(const std::string& line) override { logs.push_back(line); }
  void Checkpoint(int64_t step, const std::string& path) override {
    checkpoints[step] = path;
    if (cancel_ != nullptr && step == cancel_step_) cancel_->Cancel();
  }
  std::map<int64_t, std::string> checkpoints;
  std::vector<std::string> logs;

 private:
  CancellationToken* cancel_;
  int64_t cancel_step_;
};

struct StageRun {
  Status status;
  std::vector<float> params;
  std::map<int64_t, std::string> checkpoints;
  std::vector<std::string> logs;
};

StageRun RunRegressStageTraining(const std::string& dir, const std::string& resume_path,
                                 int64_t cancel_after, bool exact, int64_t metrics_every = 1) {
  const RegressOptions ro{.seed = 8, .hidden = 16, .dataset_size = 512, .global_batch = 16};
  RegressModel model(ro);
  dds::ParticipantOptions po;
  static const int domain = wla3::testing::UniqueDomain();  // one per process, held to exit
  po.domain = domain;
  CancellationToken cancel;
  RecordingReporter reporter(cancel_after > 0 ? &cancel : nullptr, cancel_after);
  StageContext ctx;
  ctx.attempt.attempt_id = "loop-test-" + std::to_string(::getpid()) + dir;
  ctx.attempt.artifact_dir = dir;
  ctx.attempt.checkpoint_interval = 3;
  ctx.attempt.resume_path = resume_path;
  ctx.reporter = &reporter;
  ctx.cancel = &cancel;
  ctx.open_transport = collective::TransportFactoryFor(&po);
  for (const auto& [k, v] :
       std::vector<std::pair<std::string, jobs::OptionValue>>{{"lease_ms", int64_t{1000}},
                                                              {"learning_rate", 3e-3},
                                                              {"weight_decay", 0.01},
                                                              {"ema_rho", 0.9},
                                                              {"hash_every", int64_t{4}},
                                                              {"max_skipped_steps", int64_t{10}},
                                                              {"metrics_every", metrics_every},
                                                              {"timeout_ms", int64_t{5000}},
                                                              {"min_world", int64_t{0}}}) {
    ctx.options.Set(k, v);
  }
  StageTraining t;
  t.name = "regress";
  t.branch_names = {"smooth", "product"};
  t.total_steps = 12;
  if (exact) {
    t.model_config = "regress-test";
    t.arena = &model.arena();
  } else {
    t.save = [&](int64_t step, const std::string& path) {
      nn::TrainingState st;
      st.step = step;
      return nn::SaveCheckpoint(path, "regress-test", model.arena(), st);
    };
  }
  StageRun out;
  out.status = RunStageTraining(ctx, &model, t, ro.global_batch).status();
  out.params.assign(model.arena().data(), model.arena().data() + model.arena().size());
  out.checkpoints = reporter.checkpoints;
  out.logs = reporter.logs;
  return out;
}

// One parsed JSON object per line of `path`.
std::vector<nlohmann::json> JsonLines(const std::string& path) {
  std::vector<nlohmann::json> rows;
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) rows.push_back(nlohmann::json::parse(line));
  return rows;
}

TEST(StageTraining, MetricsEveryZeroWritesNoHistoryAndTrainsTheSame) {
  const std::string base = TempPath("stage-nohistory");
  const StageRun with = RunRegressStageTraining(base + "/with", "", 0, true, 1);
  const StageRun without = RunRegressStageTraining(base + "/without", "", 0, true, 0);
  ASSERT_TRUE(with.status.ok()) << with.status.ToString();
  ASSERT_TRUE(without.status.ok()) << without.status.ToString();
  EXPECT_TRUE(std::filesystem::exists(base + "/with/metrics.jsonl"));
  EXPECT_FALSE(std::filesystem::exists(base + "/without/metrics.jsonl"));
  EXPECT_EQ(with.params, without.params);
}

TEST(StageTraining, AResumedAttemptEndsWithTheParametersOfAnUninterruptedOne) {
  const std::string base = TempPath("stage");
  const StageRun straight = RunRegressStageTraining(base + "/straight", "", 0, true);
  ASSERT_TRUE(straight.status.ok()) << straight.status.ToString();
  // The metric history: one row per step, step first, every branch and timing.
  const std::vector<nlohmann::json> rows = JsonLines(base + "/straight/metrics.jsonl");
  ASSERT_EQ(12u, rows.size());
  for (size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(int64_t(i + 1), rows[i]["step"]);
  for (const char* key : {"time_ms", "world", "generation", "skipped", "lr", "grad_norm",
                          "loss_smooth", "loss_product", "ema_smooth", "ema_product",
                          "samples_per_s", "compute_ms", "comm_ms", "comm_wait_ms", "wait_ms"})
    EXPECT_TRUE(rows.back().contains(key)) << key << " in " << rows.back().dump();
  EXPECT_GT(rows.back()["grad_norm"].get<double>(), 0.0);
  EXPECT_TRUE(rows.back()["ema_smooth"].is_number()) << rows.back().dump();  // set: targets
  EXPECT_GT(rows.back()["samples_per_s"].get<double>(), 0.0);
  const StageRun cut = RunRegressStageTraining(base + "/cut", "", 6, true);
  ASSERT_EQ(Code::kCancelled, cut.status.code()) << cut.status.ToString();
  ASSERT_EQ(1u, cut.checkpoints.count(6));
  Expected<nn::CheckpointInfo> info = nn::InspectCheckpoint(cut.checkpoints.at(6));
  ASSERT_TRUE(info.ok()) << info.status().ToString();
  EXPECT_TRUE(info->has_optimizer);
  EXPECT_EQ(0u, info->state.data_cursor.find("wla3.loop/1 step=6 ")) << info->state.data_cursor;
  const StageRun resumed =
      RunRegressStageTraining(base + "/resumed", cut.checkpoints.at(6), 0, true);
  ASSERT_TRUE(resumed.status.ok()) << resumed.status.ToString();
  EXPECT_EQ(0, std::memcmp(straight.params.data(), resumed.params.data(),
                           straight.params.size() * sizeof(float)));
  const std::vector<nlohmann::json> resumed_rows = JsonLines(base + "/resumed/metrics.jsonl");
  ASSERT_EQ(6u, resumed_rows.size());  // steps 7..12: the resumed trajectory only
  EXPECT_EQ(7, resumed_rows.front()["step"]);
  EXPECT_EQ(rows.back()["loss_smooth"], resumed_rows.back()["loss_smooth"]);
  // The final checkpoint is the trained model: parameters and step, no resume state.
  Expected<nn::CheckpointInfo> final_info = nn::InspectCheckpoint(resumed.checkpoints.at(12));
  ASSERT_TRUE(final_info.ok()) << final_info.status().ToString();
  EXPECT_FALSE(final_info->has_optimizer);
  EXPECT_EQ(12, final_info->state.step);
  // A checkpoint with parameters only (written by a caller's own save) still resumes,
  // at its step, and says what it lacks.
  const StageRun old = RunRegressStageTraining(base + "/old", "", 6, false);
  ASSERT_EQ(1u, old.checkpoints.count(6));
  const StageRun from_old =
      RunRegressStageTraining(base + "/from-old", old.checkpoints.at(6), 0, true);
  ASSERT_TRUE(from_old.status.ok()) << from_old.status.ToString();
  int said = 0;
  for (const std::string& line : from_old.logs) {
    said += line.find("has no AdamW moments and loss EMA: resuming at step 6") != std::string::npos;
  }
  EXPECT_EQ(1, said) << ::testing::PrintToString(from_old.logs);
  EXPECT_NE(0, std::memcmp(straight.params.data(), from_old.params.data(),
                           straight.params.size() * sizeof(float)))
      << "fresh moments and EMA should have changed the result";
  std::error_code ec;
  std::filesystem::remove_all(base, ec);
  std::filesystem::remove(std::filesystem::path(base).parent_path(), ec);  // if empty
}

// An attempt lost after it wrote its final checkpoint (a peer died while the ranks were
// leaving) is rescheduled with that checkpoint as its resume point: the new attempt has
// nothing to train, says so, keeps the parameters and writes the final checkpoint again.
TEST(StageTraining, AnAttemptResumedAtTheLastStepFinishesWithoutTraining) {
  const std::string base = TempPath("stage-done");
  const StageRun straight = RunRegressStageTraining(base + "/straight", "", 0, true);
  ASSERT_TRUE(straight.status.ok()) << straight.status.ToString();
  ASSERT_EQ(1u, straight.checkpoints.count(12));
  const StageRun again =
      RunRegressStageTraining(base + "/again", straight.checkpoints.at(12), 0, true);
  ASSERT_TRUE(again.status.ok()) << again.status.ToString();
  EXPECT_EQ(0, std::memcmp(straight.params.data(), again.params.data(),
                           straight.params.size() * sizeof(float)));
  ASSERT_EQ(1u, again.checkpoints.count(12));
  int said = 0;
  for (const std::string& line : again.logs)
    said +=
        line.find("already at the last step 12; finishing without training") != std::string::npos;
  EXPECT_EQ(1, said) << ::testing::PrintToString(again.logs);
  std::error_code ec;
  std::filesystem::remove_all(base, ec);
  std::filesystem::remove(std::filesystem::path(base).parent_path(), ec);  // if empty
}

}  // namespace
}  // namespace wla3::stages
