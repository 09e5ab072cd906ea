#include "wla3/stages/wlam_stage.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "wla3/common/check.h"
#include "wla3/common/hash.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/stages/stage_training.h"
#include "wla3/tensor/rng.h"

namespace wla3::stages {

using tensor::Tensor;

Status WlamTrainOptions::Validate() const {
  WLA3_RETURN_IF_ERROR(model.Validate());
  auto fail = [](const std::string& rule) {
    return Status::InvalidArgument("Violated constraint: WlamTrainOptions::" + rule);
  };
  if (h_min < 1 || h_max < h_min) return fail("1 <= h_min <= h_max");
  if (dropout_p < 0.0f || dropout_p > 1.0f) return fail("0 <= dropout_p <= 1");
  if (global_batch < 1) return fail("global_batch >= 1");
  if (lambda_pixel < 0 || lambda_flow < 0 || lambda_depth < 0 || lambda_state < 0 ||
      lambda_flow_patch < 0 || lambda_overlap < 0 || beta < 0)
    return fail("loss weights >= 0");
  return Status::Ok();
}

std::vector<float> WlamTrainOptions::BranchWeights() const {
  std::vector<float> w(wlam::kNumBranches);
  w[wlam::kPixel] = lambda_pixel;
  w[wlam::kFlow] = lambda_flow;
  w[wlam::kDepth] = lambda_depth;
  w[wlam::kState] = lambda_state;
  w[wlam::kFlowPatch] = lambda_flow_patch;
  w[wlam::kKl] = beta;
  w[wlam::kOverlap] = lambda_overlap;
  return w;
}

std::vector<bool> WlamTrainOptions::BranchNormalise() const {
  std::vector<bool> n(wlam::kNumBranches, false);
  for (int b = 0; b < wlam::kNumReconstruction; ++b) n[b] = normalise_reconstruction;
  return n;
}

Expected<WlamTrainOptions> WlamTrainOptionsFrom(const jobs::StageOptions& so, uint64_t seed) {
  WlamTrainOptions o;
  WLA3_ASSIGN_OR_RETURN(o.model, wlam::WlamOptions::Preset(so.GetString("model")));
  WLA3_ASSIGN_OR_RETURN(o.model.inputs, wlam::ParseInputVariant(so.GetString("inputs")));
  o.seed = seed;
  o.h_min = static_cast<int>(so.GetInt("h_min"));
  o.h_max = static_cast<int>(so.GetInt("h_max"));
  o.overlap = so.GetBool("overlap");
  o.dropout = so.GetBool("dropout");
  o.normalise_reconstruction = so.GetBool("normalise");
  o.dropout_p = static_cast<float>(so.GetFloat("dropout_p"));
  o.lambda_pixel = static_cast<float>(so.GetFloat("lambda_pixel"));
  o.lambda_flow = static_cast<float>(so.GetFloat("lambda_flow"));
  o.lambda_depth = static_cast<float>(so.GetFloat("lambda_depth"));
  o.lambda_state = static_cast<float>(so.GetFloat("lambda_state"));
  o.lambda_flow_patch = static_cast<float>(so.GetFloat("lambda_flow_patch"));
  o.lambda_overlap = static_cast<float>(so.GetFloat("lambda_overlap"));
  o.beta = static_cast<float>(so.GetFloat("beta"));
  o.global_batch = so.GetInt("global_batch");
  return o;
}

namespace {

// The model keeps change statistics for every offset training draws.
WlamTrainOptions WithOffsetStatistics(WlamTrainOptions o) {
  o.model.max_offset = std::max(o.model.max_offset, o.h_max);
  return o;
}

}  // namespace

WlamTrainModel::WlamTrainModel(const WlamDataset* data, const WlamTrainOptions& options)
    : data_(data),
      options_(WithOffsetStatistics(options)),
      arena_(options.seed),
      model_(arena_, options_.model) {
  WLA3_CHECK(options.Validate().ok()) << options.Validate().ToString();
  WLA3_CHECK(data->image_size() == options.model.image_size)
      << "dataset frames " << data->image_size() << " px, model " << options.model.image_size;
  float mean[wlam::kStateDim], sd[wlam::kStateDim];
  data->StateStatistics(mean, sd);
  model_.SetStateStatistics(mean, sd);
  // Every row, 1..max_offset: annotation reads h = 1 whatever the training range.
  for (int h = 1; h <= options_.model.max_offset; ++h) {
    float change_sd[wlam::kStateDim];
    data->StateChangeStatistics(h, sd, change_sd);
    model_.SetStateChangeStatistics(h, change_sd);
  }
  if (data->flow_h() > 0) {
    float rms[wlam::kNumFlowPatchStats];
    data->FlowPatchStatistics(static_cast<int>(options.model.patch), rms);
    model_.SetFlowPatchStatistics(rms);
  }
  const int span = options.h_max + (options.overlap && options.h_max > 1 ? options.h_max - 1 : 0);
  for (size_t e = 0; e < data->episodes().size(); ++e) {
    const WlamEpisode& ep = data->episodes()[e];
    if (ep.Streams(options.model).kept() == 0) continue;  // nothing the variant can see
    for (int t = 0; t + span < ep.steps; ++t) index_.emplace_back(static_cast<int>(e), t);
  }
}

WlamTrainModel::~WlamTrainModel() = default;

WlamTrainModel::Draw WlamTrainModel::DrawSample(int64_t step, int64_t k) const {
  WLA3_CHECK(!index_.empty()) << "no transitions to sample";
  const int64_t global_step = step + options_.step_offset;
  const uint64_t pick = tensor::HashCounter(
      options_.seed, static_cast<uint64_t>(global_step * options_.global_batch + k));
  const auto& [e, t] = index_[pick % index_.size()];
  Draw d;
  d.episode = e;
  d.t = t;
  tensor::Rng rng(SampleSeed(options_.seed, global_step, k));
  const wlam::StreamMask recorded = data_->episodes()[e].Streams(options_.model);
  d.mask = wlam::SampleStreamMask(recorded, options_.dropout ? options_.dropout_p : 0.0f, rng);
  d.h = options_.h_min;
  if (options_.h_max > options_.h_min)
    d.h += static_cast<int>(rng.NextU64() %
                            static_cast<uint64_t>(options_.h_max - options_.h_min + 1));
  const uint64_t shift = rng.NextU64();
  if (options_.overlap && d.h > 1) d.delta = 1 + static_cast<int>(shift % (d.h - 1));
  return d;
}

void WlamTrainModel::Forward(int64_t step, int64_t begin, int64_t end, float* counts,
                             float* numerators) {
  for (int b = 0; b < wlam::kNumBranches; ++b) counts[b] = numerators[b] = 0.0f;
  tape_.reset();
  for (Tensor& n : numerators_) n = Tensor();
  const int64_t n = end - begin;
  if (n <= 0) return;
  const wlam::WlamOptions& mo = options_.model;
  wlam::TransitionBatch batch(mo, n), shifted(mo, n);
  std::vector<float> ones(static_cast<size_t>(n), 1.0f), pairs(static_cast<size_t>(n), 0.0f);
  bool any_pair = false;
  for (int64_t i = 0; i < n; ++i) {
    const int64_t k = begin + i;
    const Draw d = DrawSample(step, k);
    const WlamEpisode& ep = data_->episodes()[d.episode];
    data_->Fill(ep, d.t, d.h, model_, &batch, i);
    wlam::ApplyStreamMask(d.mask, i, &batch);
    // The noise comes after the mask and shift in the sample's stream of draws.
    tensor::Rng rng(SampleSeed(options_.seed, step + options_.step_offset, k) ^ 0x6e6f697365ull);
    for (int j = 0; j < wlam::kLatentDim; ++j) batch.noise[i * wlam::kLatentDim + j] = rng.Normal();
    if (d.delta > 0) {
      // The shifted window sees the same streams as the first one.
      data_->Fill(ep, d.t + d.delta, d.h, model_, &shifted, i);
      wlam::ApplyStreamMask(d.mask, i, &shifted);
      pairs[i] = 1.0f;
      any_pair = true;
    }
  }
  tape_ = std::make_unique<tensor::Tape>();
  wlam::EncoderOutput e = model_.Encode(batch);
  Tensor logvar = e.Logvar();
  Tensor z = tensor::Reparameterize(e.mu, logvar, batch.NoiseTensor());
  wlam::DecoderOutput dec = model_.Decode(batch, z);
  std::array<wlam::LossTerm, wlam::kNumReconstruction> rec =
      wlam::ReconstructionLosses(mo, batch, dec);
  std::array<wlam::LossTerm, wlam::kNumBranches> terms;
  for (int b = 0; b < wlam::kNumReconstruction; ++b) terms[b] = rec[b];
  terms[wlam::kKl] = wlam::KlTerm(e.mu, logvar, ones);
  if (any_pair) {
    wlam::EncoderOutput e2 = model_.Encode(shifted);
    terms[wlam::kOverlap] = wlam::OverlapTerm(e.mu, e2.mu, pairs);
  }
  for (int b = 0; b < wlam::kNumBranches; ++b) {
    counts[b] = static_cast<float>(terms[b].count);
    if (terms[b].count > 0) {
      numerators_[b] = terms[b].numerator;
      numerators[b] = terms[b].numerator.item();
    }
  }
}

void WlamTrainModel::Backward(const float* weights) {
  if (!tape_) return;
  Tensor total;
  for (int b = 0; b < wlam::kNumBranches; ++b) {
    if (!numerators_[b].defined() || weights[b] == 0.0f) continue;
    Tensor part = tensor::Scale(numerators_[b], weights[b]);
    total = total.defined() ? tensor::Add(total, part) : part;
  }
  if (total.defined()) tape_->Backward(total);
  tape_.reset();
  for (Tensor& n : numerators_) n = Tensor();
}

namespace {

class WlamStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    const jobs::StageOptions& so = ctx.options;
    WLA3_ASSIGN_OR_RETURN(WlamTrainOptions to, WlamTrainOptionsFrom(so, ctx.attempt.seed));
    WlamDatasetOptions dso;
    dso.flow_h = to.h_max;
    dso.max_episodes = static_cast<int>(so.GetInt("max_episodes"));
    if (so.GetBool("probe_holdout"))
      dso.exclude_probe_test_mod = static_cast<int>(so.GetInt("test_seed_mod"));
    const std::string data_dir = ResolvePath(ctx.attempt.artifact_dir, so.GetString("data"));
    ctx.reporter->Log("wlam: loading episodes from " + data_dir +
                      " (offsets h=" + std::to_string(to.h_min) + ".." + std::to_string(to.h_max) +
                      ", flow targets at h=" + std::to_string(to.h_max) + ")");
    Expected<WlamDataset> data = WlamDataset::Load(data_dir, dso);
    if (!data.ok()) return data.status().WithContext("wlam data");
    if (dso.exclude_probe_test_mod > 0)
      ctx.reporter->Log("wlam: " + std::to_string(data->held_out()) +
                        " episodes held out as the probe's test split (seed % " +
                        std::to_string(dso.exclude_probe_test_mod) +
                        " == " + std::to_string(dso.exclude_probe_test_mod - 1) + ")");
    to.model.image_size = data->image_size();
    WLA3_RETURN_IF_ERROR(to.Validate().WithContext("wlam"));
    WlamTrainModel model(&*data, to);
    if (model.num_transitions() == 0)
      return Status::InvalidArgument("wlam: no transition in " + data_dir + " has a stream the '" +
                                     wlam::InputVariantName(to.model.inputs) + "' inputs use");
    // Exact checkpoints (RunStageTraining): parameters, AdamW moments and the loop state,
    // so a resumed attempt continues as the uninterrupted run would. The loop's step is
    // the global step, so the sampler needs no offset.
    StageTraining t;
    t.name = "wlam";
    for (int b = 0; b < wlam::kNumBranches; ++b) t.branch_names.push_back(wlam::BranchName(b));
    t.branch_weights = to.BranchWeights();
    t.normalise = false;
    t.branch_normalise = to.BranchNormalise();
    t.total_steps = so.GetInt("steps");
    t.model_config = model.model().options().ConfigString();
    t.arena = &model.arena();
    WLA3_ASSIGN_OR_RETURN(StageTrainingResult tr,
                          RunStageTraining(ctx, &model, t, to.global_batch));
    const TrainingResult& r = tr.result;
    const std::vector<float>& first_loss = tr.first_loss;
    const std::string& final_path = tr.final_checkpoint;
    const int64_t total_steps = t.total_steps;
    std::ostringstream out;
    out << "{\"rank\": " << ctx.attempt.rank << ", \"steps\": " << total_steps
        << ", \"world\": " << r.world << ", \"transitions\": " << model.num_transitions()
        << ", \"episodes\": " << data->episodes().size()
        << ", \"held_out_episodes\": " << data->held_out() << ", \"h_min\": " << to.h_min
        << ", \"h_max\": " << to.h_max << ", \"inputs\": \""
        << wlam::InputVariantName(to.model.inputs) << "\", \"dim\": " << to.model.dim;
    for (int b = 0; b < wlam::kNumBranches; ++b) {
      out << ", \"first_" << wlam::BranchName(b)
          << "\": " << JsonValue(first_loss.empty() ? NAN : first_loss[b]) << ", \"loss_"
          << wlam::BranchName(b) << "\": " << JsonValue(r.branch_loss[b]);
    }
    out << ", \"param_hash\": \"" << Hex64(r.param_hash)
        << "\", \"samples_per_s\": " << r.samples_per_s << ", \"checkpoint\": \"" << final_path
        << "\"}";
    return out.str();
  }
};

}  // namespace

std::unique_ptr<Stage> MakeWlamStage() { return std::make_unique<WlamStage>(); }

}  // namespace wla3::stages
