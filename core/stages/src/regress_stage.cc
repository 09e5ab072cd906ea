#include "wla3/stages/regress_stage.h"

#include <cmath>
#include <optional>
#include <sstream>

#include "wla3/common/hash.h"
#include "wla3/common/log.h"
#include "wla3/stages/stage_training.h"
#include "wla3/tensor/ops.h"
#include "wla3/tensor/rng.h"
#include "wla3/tensor/threading.h"

namespace wla3::stages {

using tensor::Shape;
using tensor::Tensor;

RegressModel::RegressModel(const RegressOptions& options)
    : options_(options), arena_(options.seed) {
  fc1_ = nn::Linear(arena_, "regress.fc1", kFeatures, options.hidden);
  fc2_ = nn::Linear(arena_, "regress.fc2", options.hidden, options.hidden);
  fc3_ = nn::Linear(arena_, "regress.fc3", options.hidden, 2);
  const size_t cap = static_cast<size_t>(options.global_batch);
  x_.reserve(cap * kFeatures);
  y_.reserve(cap * 2);
  mask_.reserve(cap * 2);
}

RegressModel::~RegressModel() = default;

int64_t RegressModel::BatchIndex(int64_t step, int64_t k) const {
  return static_cast<int64_t>(
      tensor::HashCounter(options_.seed, static_cast<uint64_t>(step * options_.global_batch + k)) %
      static_cast<uint64_t>(options_.dataset_size));
}

void RegressModel::Sample(int64_t index, float* x, float* y, float* mask) const {
  tensor::Rng rng(tensor::HashCounter(options_.seed ^ 0x7265, static_cast<uint64_t>(index)));
  for (int j = 0; j < kFeatures; ++j) x[j] = 2.0f * rng.Uniform() - 1.0f;
  float smooth = 0.0f;
  for (int j = 0; j < kFeatures; ++j) {
    smooth += (1.0f + float(j) / kFeatures) * std::sin(1.5f * x[j]);
  }
  y[0] = smooth / kFeatures;
  y[1] = x[0] * x[1] + 0.5f * x[2];
  mask[0] = 1.0f;
  mask[1] = tensor::HashCounter(options_.seed ^ 0x6d61, static_cast<uint64_t>(index)) % 4 != 0
                ? 1.0f
                : 0.0f;
  if (mask[1] == 0.0f) y[1] = 0.0f;  // absent, not a value
}

void RegressModel::Forward(int64_t step, int64_t begin, int64_t end, float* counts,
                           float* numerators) {
  const int64_t n = end - begin;
  counts[0] = counts[1] = 0.0f;
  numerators[0] = numerators[1] = 0.0f;
  tape_.reset();
  numerators_ = Tensor();
  if (n <= 0) return;
  x_.resize(n * kFeatures);
  y_.resize(n * 2);
  mask_.resize(n * 2);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t k = begin + i;
    float* x = x_.data() + i * kFeatures;
    Sample(BatchIndex(step, k), x, y_.data() + 2 * i, mask_.data() + 2 * i);
    tensor::Rng jitter(SampleSeed(options_.seed, step, k));
    for (int j = 0; j < kFeatures; ++j) x[j] += 0.01f * jitter.Normal();
    counts[0] += mask_[2 * i];
    counts[1] += mask_[2 * i + 1];
  }
  tape_ = std::make_unique<tensor::Tape>();
  Tensor x = Tensor::FromVector({n, kFeatures}, x_);
  Tensor y = Tensor::FromVector({n, 2}, y_);
  Tensor mask = Tensor::FromVector({n, 2}, mask_);
  Tensor h = fc2_.ForwardGelu(fc1_.ForwardGelu(x));
  Tensor pred = fc3_.Forward(h);
  numerators_ = tensor::Sum(tensor::Mul(tensor::Square(tensor::Sub(pred, y)), mask), {0});
  numerators[0] = numerators_.data()[0];
  numerators[1] = numerators_.data()[1];
}

void RegressModel::Backward(const float* weights) {
  if (!tape_) return;
  Tensor w = Tensor::FromVector({2}, {weights[0], weights[1]});
  Tensor loss = tensor::SumAll(tensor::Mul(numerators_, w));
  tape_->Backward(loss);
  tape_.reset();
  numerators_ = Tensor();
}

namespace {

class RegressStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    auto get_int = [&](const char* name, int64_t def) {
      return ctx.options.Has(name) ? ctx.options.GetInt(name) : def;
    };
    auto get_float = [&](const char* name, double def) {
      return ctx.options.Has(name) ? ctx.options.GetFloat(name) : def;
    };
    if (get_int("threads", 0) > 0) tensor::SetNumThreads(static_cast<int>(get_int("threads", 0)));
    RegressOptions ro;
    ro.seed = ctx.attempt.seed;
    ro.hidden = get_int("hidden", 32);
    ro.dataset_size = get_int("dataset_size", 4096);
    ro.global_batch = get_int("global_batch", 64);
    RegressModel model(ro);

    const int64_t lease_ms = get_int("lease_ms", 1500);
    Expected<std::unique_ptr<collective::Transport>> transport = ctx.OpenTransport(lease_ms);
    if (!transport.ok()) return transport.status().WithContext("regress");

    TrainingLoopOptions to;
    to.steps = get_int("steps", 50);
    to.global_batch = ro.global_batch;
    to.learning_rate = static_cast<float>(get_float("learning_rate", 3e-3));
    to.ema_rho = static_cast<float>(get_float("ema_rho", 0.9));
    to.hash_every = get_int("hash_every", 10);
    to.max_skipped_steps = get_int("max_skipped_steps", 10);
    to.timeout_ms = get_int("timeout_ms", 10000);
    to.bucket_floats = static_cast<size_t>(get_int("bucket_floats", int64_t{1} << 20));
    if (ctx.options.Has("overlap_exchange")) {
      to.overlap = ParseExchangeOverlap(ctx.options.GetString("overlap_exchange"));
    }
    to.membership.initial_world = ctx.attempt.world;
    to.membership.max_world = std::max(ctx.attempt.world, 1);
    to.membership.min_world = static_cast<int>(get_int("min_world", ctx.attempt.world));
    to.membership.lease_ms = lease_ms;
    std::optional<StepTrace> trace;
    if (ctx.options.Has("trace") && ctx.options.GetBool("trace")) {
      trace.emplace(0, get_int("trace_steps", 100));
      to.trace = &*trace;
    }
    TrainingLoop loop(&model, transport->get(), to);
    Expected<TrainingResult> r =
        loop.Run([&] { return ctx.cancel->cancelled(); },
                 [&](const StepReport& s) {
                   ctx.reporter->Progress(s.step + 1, to.steps,
                                          {{"loss_smooth", s.branch_loss[0]},
                                           {"loss_product", s.branch_loss[1]},
                                           {"ema_smooth", s.ema[0]},
                                           {"ema_product", s.ema[1]},
                                           {"world", s.world},
                                           {"compute_ms", s.compute_ms},
                                           {"comm_ms", s.comm_ms},
                                           {"wait_ms", s.wait_ms}});
                 });
    if (trace) WriteTrace(ctx, *trace, "regress");
    if (!r.ok()) return r.status().WithContext("regress rank " + std::to_string(ctx.attempt.rank));
    std::ostringstream out;
    out << "{\"rank\": " << ctx.attempt.rank << ", \"steps\": " << r->steps
        << ", \"world\": " << r->world << ", \"generation\": " << r->generation
        << ", \"skipped_steps\": " << r->skipped_steps << ", \"loss_smooth\": " << r->branch_loss[0]
        << ", \"loss_product\": " << r->branch_loss[1] << ", \"ema_smooth\": " << r->ema[0]
        << ", \"ema_product\": " << r->ema[1] << ", \"param_hash\": \"" << Hex64(r->param_hash)
        << "\", \"samples_per_s\": " << r->samples_per_s << "}";
    return out.str();
  }
};

}  // namespace

std::unique_ptr<Stage> MakeRegressStage() { return std::make_unique<RegressStage>(); }

}  // namespace wla3::stages
