#include "wla3/policy/gpm_policy.h"

#include <algorithm>
#include <fstream>

#include "wla3/common/hash.h"
#include "wla3/models/gpm/gpm.h"
#include "wla3/models/gpm/inference.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/policy/embodiment.h"
#include "wla3/tensor/threading.h"

namespace wla3::policy {
namespace gpm = models::gpm;
namespace {

class GpmChunkPolicy final : public Policy {
 public:
  GpmChunkPolicy(std::unique_ptr<gpm::GpmPolicy> model, PolicyMetadata meta, int threads,
                 float rtc_max_guidance, float noise_scale)
      : model_(std::move(model)),
        meta_(std::move(meta)),
        threads_(threads),
        rtc_max_guidance_(rtc_max_guidance),
        noise_scale_(noise_scale) {}

  const PolicyMetadata& metadata() const override { return meta_; }

  Status Infer(const Observation& obs, uint64_t seed, const RtcGuide* guide, ChunkOut* out,
               bool* guided) override {
    // The OpenMP thread count is a per-thread setting: apply it on the thread that runs
    // the ops, whichever that is.
    if (tensor::NumThreads() != threads_) tensor::SetNumThreads(threads_);
    in_.embodiment = obs.embodiment;
    in_.instruction = obs.instruction;
    in_.state = obs.state;
    in_.images.resize(meta_.cameras.size());
    for (size_t i = 0; i < meta_.cameras.size(); ++i) {
      const CameraImage* im = obs.FindRgb(meta_.cameras[i]);  // present: CheckObservation
      gpm::PolicyImage& p = in_.images[i];
      p.camera = im->camera;
      p.height = im->height;
      p.width = im->width;
      p.rgb = im->data;
    }
    io_.flow_steps = meta_.flow_steps;
    io_.seed = seed;
    io_.noise_scale = noise_scale_;
    io_.rtc.max_guidance = rtc_max_guidance_;
    io_.rtc.weight.clear();
    io_.rtc.target.clear();
    const int da = meta_.action_dim;
    if (guide != nullptr) {
      const int rows = std::clamp(guide->rows, 0, std::min(kHorizonMax, gpm::kChunkSteps));
      io_.rtc.weight.assign(guide->weight.begin(), guide->weight.begin() + rows);
      io_.rtc.target.resize(static_cast<size_t>(rows) * static_cast<size_t>(da));
      for (int i = 0; i < rows; ++i)
        for (int j = 0; j < da; ++j)
          io_.rtc.target[static_cast<size_t>(i * da + j)] = guide->target[i][j];
    }
    WLA3_ASSIGN_OR_RETURN(gpm::PolicyChunk c, model_->Predict(in_, io_));
    if (c.steps < 1 || c.steps > kHorizonMax || c.action_dim != meta_.action_dim ||
        c.actions.size() != static_cast<size_t>(c.steps) * gpm::kActionDim)
      return Status::Internal("GPM chunk has " + std::to_string(c.steps) + " steps of " +
                              std::to_string(c.action_dim) + " actions (" +
                              std::to_string(c.actions.size()) + " values)");
    out->horizon = std::min(c.steps, meta_.horizon);
    out->action_dim = c.action_dim;
    for (int i = 0; i < out->horizon; ++i)
      for (int j = 0; j < kDimMax; ++j)
        out->actions[i][j] =
            j < c.action_dim ? c.actions[static_cast<size_t>(i) * gpm::kActionDim + j] : 0.0f;
    out->SetMask();
    out->latents_valid = c.latents.size() == static_cast<size_t>(c.steps) * gpm::kLatentDim;
    if (out->latents_valid)
      for (int i = 0; i < out->horizon; ++i)
        for (int j = 0; j < kDimMax && j < gpm::kLatentDim; ++j)
          out->latents[i][j] = c.latents[static_cast<size_t>(i) * gpm::kLatentDim + j];
    if (guided != nullptr) *guided = io_.rtc.active();
    return Status::Ok();
  }

 private:
  std::unique_ptr<gpm::GpmPolicy> model_;
  PolicyMetadata meta_;
  int threads_;
  float rtc_max_guidance_;
  float noise_scale_;
  gpm::PolicyObservation in_;  // reused
  gpm::InferenceOptions io_;   // reused
};

// The checkpoint's normalisation statistics for one embodiment (the frozen gpm.norm.*
// parameters, rows by embodiment index), read by loading the checkpoint into a model of
// its own configuration: the inference API does not expose them, and the status topic
// publishes them. Errors: as LoadCheckpoint.
Status ReadNormStats(const std::string& path, const std::string& embodiment, PolicyMetadata* m) {
  WLA3_ASSIGN_OR_RETURN(nn::CheckpointInfo info, nn::InspectCheckpoint(path));
  WLA3_ASSIGN_OR_RETURN(gpm::GpmOptions o, gpm::GpmOptions::FromConfigString(info.model_config));
  nn::ParameterArena arena(0);
  gpm::GpmModel model(arena, o);
  nn::TrainingState state;
  WLA3_RETURN_IF_ERROR(nn::LoadCheckpoint(path, info.model_config, arena, &state));
  const int row = gpm::EmbodimentIndex(embodiment);
  if (row < 0) return Status::InvalidArgument("unknown embodiment " + embodiment);
  auto read = [&](const char* name, int cols, int n, std::vector<float>* out) {
    const nn::ParamId id = arena.Find(name);
    if (id < 0) return;
    const float* p = arena.data() + arena.info(id).offset + static_cast<size_t>(row) * cols;
    out->assign(p, p + n);
  };
  read("gpm.norm.state_mean", gpm::kPolicyStateDim, m->state_dim, &m->state_mean);
  read("gpm.norm.state_std", gpm::kPolicyStateDim, m->state_dim, &m->state_std);
  read("gpm.norm.action_mean", gpm::kActionDim, m->action_dim, &m->action_mean);
  read("gpm.norm.action_std", gpm::kActionDim, m->action_dim, &m->action_std);
  return Status::Ok();
}

}  // namespace

Status GpmPolicyOptions::Validate() const {
  if (checkpoint.empty())
    return Status::InvalidArgument("GpmPolicyOptions: checkpoint is required");
  if (flow_steps < 1 || flow_steps > 1000)
    return Status::InvalidArgument("GpmPolicyOptions: flow_steps must be within 1..1000");
  if (!(fps > 0)) return Status::InvalidArgument("GpmPolicyOptions: fps must be > 0");
  if (threads < 1 || threads > 256)
    return Status::InvalidArgument("GpmPolicyOptions: threads must be within 1..256");
  if (!(rtc_max_guidance > 0.0f && rtc_max_guidance <= 100.0f))
    return Status::InvalidArgument("GpmPolicyOptions: rtc_max_guidance must be within (0, 100]");
  if (!(noise_scale >= 0.0f && noise_scale <= 2.0f))
    return Status::InvalidArgument("GpmPolicyOptions: noise_scale must be within [0, 2]");
  return Status::Ok();
}

Expected<std::string> FileSha256(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) return Status::IoError("cannot read " + path);
  Sha256 h;
  std::vector<char> buf(1 << 16);
  while (f) {
    f.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    if (f.gcount() > 0) h.Update(buf.data(), static_cast<size_t>(f.gcount()));
  }
  if (f.bad()) return Status::IoError("read error in " + path);
  return h.FinishHex();
}

Expected<std::unique_ptr<Policy>> LoadGpmPolicy(const GpmPolicyOptions& o) {
  WLA3_RETURN_IF_ERROR(o.Validate());
  const Embodiment* e = FindEmbodiment(o.embodiment);
  if (e == nullptr || gpm::NativeActionDim(o.embodiment) != e->action_dim ||
      gpm::NativeStateDim(o.embodiment) != e->state_dim)
    return Status::InvalidArgument("the policy service cannot serve embodiment '" + o.embodiment +
                                   "' (known: " + KnownEmbodiments() + ")");
  auto model = gpm::GpmPolicy::Load(o.checkpoint);
  if (!model.ok()) return model.status().WithContext("wla3-policy --checkpoint " + o.checkpoint);
  const gpm::PolicyInfo& info = (*model)->info();
  PolicyMetadata m;
  m.kind = "gpm";
  m.embodiment = e->name;
  m.state_dim = e->state_dim;
  m.action_dim = e->action_dim;
  m.horizon = gpm::kChunkSteps;
  m.fps = o.fps;
  m.flow_steps = o.flow_steps;
  m.cameras = info.cameras.empty() ? e->cameras : info.cameras;
  m.image_height = m.image_width = info.image_size;
  m.checkpoint_path = o.checkpoint;
  WLA3_ASSIGN_OR_RETURN(m.checkpoint_hash, FileSha256(o.checkpoint));
  WLA3_RETURN_IF_ERROR(ReadNormStats(o.checkpoint, m.embodiment, &m)
                           .WithContext("normalisation statistics of " + o.checkpoint));
  return std::unique_ptr<Policy>(new GpmChunkPolicy(std::move(*model), std::move(m), o.threads,
                                                    o.rtc_max_guidance, o.noise_scale));
}

}  // namespace wla3::policy
