#include "wla3/models/gpm/inference.h"

#include <cmath>
#include <optional>
#include <sstream>

#include "wla3/models/gpm/data.h"
#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/tokenizer.h"
#include "wla3/nn/checkpoint.h"

namespace wla3::models::gpm {

Status InferenceOptions::Validate() const {
  if (flow_steps < 1 || flow_steps > 1000) {
    return Status::InvalidArgument("inference: flow_steps must be in [1, 1000], got " +
                                   std::to_string(flow_steps));
  }
  if (!(noise_scale >= 0.0f && noise_scale <= 2.0f)) {
    return Status::InvalidArgument("inference: noise_scale must be in [0, 2], got " +
                                   std::to_string(noise_scale));
  }
  if (rtc.weight.size() > static_cast<size_t>(kChunkSteps)) {
    return Status::InvalidArgument("inference: rtc.weight has " +
                                   std::to_string(rtc.weight.size()) + " rows; a chunk has " +
                                   std::to_string(kChunkSteps));
  }
  for (float w : rtc.weight) {
    if (!(w >= 0.0f && w <= 1.0f)) {
      return Status::InvalidArgument("inference: rtc.weight values must be in [0, 1], got " +
                                     std::to_string(w));
    }
  }
  for (float v : rtc.target) {
    if (!std::isfinite(v)) return Status::InvalidArgument("inference: non-finite rtc.target value");
  }
  if (!(rtc.max_guidance > 0.0f && rtc.max_guidance <= 100.0f)) {
    return Status::InvalidArgument("inference: rtc.max_guidance must be in (0, 100], got " +
                                   std::to_string(rtc.max_guidance));
  }
  return Status::Ok();
}

struct GpmPolicy::Impl {
  GpmOptions options;
  Tokenizer tokenizer;
  std::unique_ptr<nn::ParameterArena> arena;
  std::optional<GpmModel> model;
  PolicyInfo info;
};

GpmPolicy::GpmPolicy(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
GpmPolicy::~GpmPolicy() = default;
const PolicyInfo& GpmPolicy::info() const { return impl_->info; }

Expected<std::unique_ptr<GpmPolicy>> GpmPolicy::Load(const std::string& path) {
  Expected<nn::CheckpointInfo> ci = nn::InspectCheckpoint(path);
  if (!ci.ok()) return ci.status().WithContext("policy checkpoint " + path);
  std::istringstream head(ci->model_config);
  std::string kind;
  head >> kind;
  if (kind != "gpm_mid" && kind != "gpm_post") {
    return Status::FailedPrecondition("policy checkpoint " + path + " is a '" + kind +
                                      "' checkpoint; a policy needs gpm_post or gpm_mid");
  }
  auto impl = std::make_unique<Impl>();
  Expected<GpmOptions> o = GpmOptions::FromConfigString(ci->model_config);
  if (!o.ok()) return o.status().WithContext("policy checkpoint " + path);
  impl->options = *o;
  WLA3_ASSIGN_OR_RETURN(impl->tokenizer, Tokenizer::Parse(impl->options.vocabulary));
  impl->arena = std::make_unique<nn::ParameterArena>(0);
  impl->model.emplace(*impl->arena, impl->options);
  nn::TrainingState state;
  Status s = nn::LoadCheckpoint(path, ci->model_config, *impl->arena, &state);
  if (!s.ok()) return s.WithContext("policy checkpoint " + path);
  PolicyInfo& info = impl->info;
  info.kind = kind;
  info.variant = VariantName(impl->options.variant);
  info.image_size = static_cast<int>(impl->options.image_size);
  info.head_crop = impl->options.head_crop;
  for (int c = 0; c < kNumCameraSlots; ++c) info.cameras.push_back(kCameraSlotNames[c]);
  info.has_latents = impl->options.HasLatentBranch();
  info.vocabulary_size = static_cast<int>(impl->tokenizer.size());
  info.num_parameters = static_cast<int64_t>(impl->arena->num_parameters());
  info.trained_steps = state.step;
  return std::make_unique<GpmPolicy>(std::move(impl));
}

Expected<PolicyChunk> GpmPolicy::Predict(const PolicyObservation& obs,
                                         const InferenceOptions& options) const {
  WLA3_RETURN_IF_ERROR(options.Validate());
  const GpmOptions& o = impl_->options;
  const GpmModel& model = *impl_->model;
  const int e = EmbodimentIndex(obs.embodiment);
  if (e < 0) {
    return Status::InvalidArgument("inference: unknown embodiment '" + obs.embodiment +
                                   "' (agibot_g1, umi_gripper or human_hand)");
  }
  const int ds = NativeStateDim(obs.embodiment), da = NativeActionDim(obs.embodiment);
  if (static_cast<int>(obs.state.size()) != ds) {
    return Status::InvalidArgument("inference: " + obs.embodiment + " state has " +
                                   std::to_string(ds) + " values, got " +
                                   std::to_string(obs.state.size()));
  }
  for (float v : obs.state) {
    if (!std::isfinite(v)) return Status::InvalidArgument("inference: non-finite state value");
  }
  PolicyEpisode ep;
  ep.embodiment = obs.embodiment;
  ep.instruction = obs.instruction;
  ep.steps = 1;
  ep.image_size = static_cast<int>(o.image_size);
  ep.state = obs.state;
  const int S = ep.image_size;
  for (const PolicyImage& im : obs.images) {
    const int slot = CameraSlot(im.camera);
    if (slot < 0) continue;
    if (im.height < 1 || im.width < 1 ||
        im.rgb.size() != static_cast<size_t>(im.height) * static_cast<size_t>(im.width) * 3) {
      return Status::InvalidArgument(
          "inference: image '" + im.camera + "' has " + std::to_string(im.rgb.size()) +
          " bytes for " + std::to_string(im.height) + "x" + std::to_string(im.width) + "x3");
    }
    ep.images[static_cast<size_t>(slot)].resize(static_cast<size_t>(S) * S * 3);
    CropResizeRgb(im.rgb.data(), im.height, im.width, slot == 0 ? o.head_crop : FrameCrop{}, S,
                  ep.images[static_cast<size_t>(slot)].data());
  }
  const RtcGuidance& rtc = options.rtc;
  if (rtc.target.size() != rtc.weight.size() * static_cast<size_t>(da)) {
    return Status::InvalidArgument("inference: rtc.target has " +
                                   std::to_string(rtc.target.size()) + " values for " +
                                   std::to_string(rtc.weight.size()) + " rows of " +
                                   std::to_string(da) + " " + obs.embodiment + " actions");
  }
  GpmBatch batch(o, 1);
  FillGpmSample(model, impl_->tokenizer, ep, 0, options.seed, &batch, 0);
  const int64_t W = o.chunk_width();
  const int64_t off = o.HasLatentBranch() ? kLatentDim : 0;
  const float* am = model.action_mean(e);
  const float* as = model.action_std(e);
  batch.noise = tensor::NormalNoise({1, kChunkSteps, W}, options.seed).ToVector();
  if (options.noise_scale != 1.0f)
    for (float& x : batch.noise) x *= options.noise_scale;
  // The guide in the model's units: the robot half of X is the standardised action.
  std::optional<SampleGuide> guide;
  if (rtc.active() && da > 0) {
    guide.emplace();
    guide->max_guidance = rtc.max_guidance;
    guide->target.assign(static_cast<size_t>(kChunkSteps * W), 0.0f);
    guide->weight.assign(static_cast<size_t>(kChunkSteps * W), 0.0f);
    for (size_t k = 0; k < rtc.weight.size(); ++k) {
      for (int j = 0; j < da; ++j) {
        const size_t at = k * static_cast<size_t>(W) + static_cast<size_t>(off + j);
        guide->target[at] = (rtc.target[k * static_cast<size_t>(da) + static_cast<size_t>(j)] -
                             ActionOrigin(o, e, obs.state.data(), j) - am[j]) /
                            as[j];
        guide->weight[at] = rtc.weight[k];
      }
    }
  }
  const std::vector<float> x =
      model.Sample(batch, options.flow_steps, guide ? &*guide : nullptr).ToVector();

  PolicyChunk chunk;
  chunk.steps = kChunkSteps;
  chunk.action_dim = da;
  chunk.valid.assign(kActionDim, 0);
  for (int j = 0; j < da; ++j) chunk.valid[static_cast<size_t>(j)] = 1;
  chunk.actions.assign(kChunkSteps * kActionDim, 0.0f);
  chunk.native.assign(static_cast<size_t>(kChunkSteps * da), 0.0f);
  if (o.HasLatentBranch()) {
    chunk.latents.assign(kChunkSteps * kLatentDim, 0.0f);
    const float* lm = model.latent_mean();
    const float* ls = model.latent_std();
    for (int k = 0; k < kChunkSteps; ++k) {
      for (int j = 0; j < kLatentDim; ++j) {
        chunk.latents[static_cast<size_t>(k * kLatentDim + j)] =
            x[static_cast<size_t>(k * W + j)] * ls[j] + lm[j];
      }
    }
  }
  for (int k = 0; k < kChunkSteps; ++k) {
    for (int j = 0; j < da; ++j) {
      const float v = x[static_cast<size_t>(k * W + off + j)] * as[j] + am[j] +
                      ActionOrigin(o, e, obs.state.data(), j);
      chunk.actions[static_cast<size_t>(k * kActionDim + j)] = v;
      chunk.native[static_cast<size_t>(k * da + j)] = v;
    }
  }
  return chunk;
}

}  // namespace wla3::models::gpm
