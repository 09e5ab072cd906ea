#include "wla3/stages/annotate_stage.h"

#include <cstring>
#include <filesystem>
#include <sstream>

#include <nlohmann/json.hpp>

#include "wla3/common/check.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/stages/wlam_stage.h"

namespace wla3::stages {

std::vector<float> SegmentMeans(const std::vector<float>& g, int transitions, int dim,
                                int segment) {
  WLA3_CHECK(segment >= 1 && static_cast<int64_t>(g.size()) == int64_t{transitions} * dim)
      << "segment means of " << g.size() << " values";
  // Prefix sums in double: every c_seg[t] is a window mean of g.
  std::vector<double> prefix(static_cast<size_t>(transitions + 1) * dim, 0.0);
  for (int t = 0; t < transitions; ++t)
    for (int j = 0; j < dim; ++j)
      prefix[(t + 1) * size_t(dim) + j] = prefix[t * size_t(dim) + j] + g[t * size_t(dim) + j];
  std::vector<float> c(g.size());
  for (int t = 0; t < transitions; ++t) {
    const int end = std::min(transitions, t + segment);
    for (int j = 0; j < dim; ++j)
      c[t * size_t(dim) + j] = static_cast<float>(
          (prefix[end * size_t(dim) + j] - prefix[t * size_t(dim) + j]) / (end - t));
  }
  return c;
}

EpisodeAnnotation AnnotateEpisode(const wlam::WlamModel& model, const WlamDataset& data,
                                  const WlamEpisode& ep, int segment, int batch) {
  WLA3_CHECK(ep.steps >= 2 && batch >= 1) << ep.path << ": " << ep.steps << " steps";
  tensor::NoGradGuard no_grad;
  const wlam::WlamOptions& o = model.options();
  EpisodeAnnotation a;
  a.episode = ep.path;
  a.latent_dim = wlam::kLatentDim;
  a.transitions = ep.steps - 1;
  a.feature_dim = static_cast<int>(o.dim);
  a.segment = segment;
  a.model_config = o.ConfigString();
  a.z_bar.resize(static_cast<size_t>(a.transitions) * wlam::kLatentDim);
  a.g.resize(static_cast<size_t>(a.transitions) * a.feature_dim);
  for (int begin = 0; begin < a.transitions; begin += batch) {
    const int n = std::min(batch, a.transitions - begin);
    wlam::TransitionBatch b(o, n);
    for (int i = 0; i < n; ++i) data.Fill(ep, begin + i, 1, model, &b, i);
    b.InputAllRecorded(o);  // complete transitions: no dropout
    wlam::EncoderOutput e = model.Encode(b);
    std::memcpy(a.z_bar.data() + size_t(begin) * wlam::kLatentDim, e.mu.data(),
                sizeof(float) * size_t(n) * wlam::kLatentDim);
    std::memcpy(a.g.data() + size_t(begin) * a.feature_dim, e.g.data(),
                sizeof(float) * size_t(n) * a.feature_dim);
  }
  a.c_seg = SegmentMeans(a.g, a.transitions, a.feature_dim, segment);
  return a;
}

Expected<LoadedWlam> LoadWlam(const std::string& checkpoint) {
  WLA3_ASSIGN_OR_RETURN(nn::CheckpointInfo info, nn::InspectCheckpoint(checkpoint));
  WLA3_ASSIGN_OR_RETURN(wlam::WlamOptions o,
                        wlam::WlamOptions::FromConfigString(info.model_config));
  LoadedWlam w;
  w.arena = std::make_unique<nn::ParameterArena>(0);
  w.model = std::make_unique<wlam::WlamModel>(*w.arena, o);
  nn::TrainingState state;
  WLA3_RETURN_IF_ERROR(nn::LoadCheckpoint(checkpoint, info.model_config, *w.arena, &state));
  return w;
}

namespace {

class AnnotateStage final : public Stage {
 public:
  Expected<std::string> Run(StageContext& ctx) override {
    const std::string dir = ctx.attempt.artifact_dir;
    const std::string ckpt = ResolvePath(dir, ctx.options.GetString("checkpoint"));
    Expected<LoadedWlam> w = LoadWlam(ckpt);
    if (!w.ok()) return w.status().WithContext("annotate: WLAM checkpoint");
    WlamDatasetOptions dso;  // no flow targets: annotation reads frames and state only
    dso.max_episodes = static_cast<int>(ctx.options.GetInt("max_episodes"));
    const std::string data_dir = ResolvePath(dir, ctx.options.GetString("data"));
    Expected<WlamDataset> data = WlamDataset::Load(data_dir, dso);
    if (!data.ok()) return data.status().WithContext("annotate data");
    if (data->image_size() != w->model->options().image_size)
      return Status::InvalidArgument(
          "annotate: episodes have " + std::to_string(data->image_size()) +
          " px frames, the WLAM was trained on " + std::to_string(w->model->options().image_size));
    const int segment = static_cast<int>(ctx.options.GetInt("segment"));
    const int batch = static_cast<int>(ctx.options.GetInt("batch"));
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    // Ranks split the episodes round-robin; each file is written by one rank.
    const auto& eps = data->episodes();
    nlohmann::json index = nlohmann::json::array();
    int64_t written = 0, transitions = 0;
    for (size_t e = 0; e < eps.size(); ++e) {
      if (ctx.cancel->cancelled()) return Status::Cancelled("annotate cancelled");
      const std::string name = std::filesystem::path(eps[e].path).stem().string() + ".wlam";
      index.push_back({{"episode", eps[e].path}, {"annotation", name}});
      if (static_cast<int>(e % size_t(ctx.attempt.world)) != ctx.attempt.rank || eps[e].steps < 2)
        continue;
      EpisodeAnnotation a = AnnotateEpisode(*w->model, *data, eps[e], segment, batch);
      a.model_config = w->model->options().ConfigString();
      WLA3_RETURN_IF_ERROR(WriteAnnotation(dir + "/" + name, a).WithContext("annotate"));
      ++written;
      transitions += a.transitions;
      ctx.reporter->Progress(static_cast<int64_t>(e + 1), static_cast<int64_t>(eps.size()),
                             {{"transitions", static_cast<double>(transitions)}});
    }
    if (ctx.attempt.rank == 0) {
      nlohmann::json j = {{"checkpoint", ckpt},
                          {"data", data_dir},
                          {"segment", segment},
                          {"latent_dim", wlam::kLatentDim},
                          {"feature_dim", w->model->options().dim},
                          {"files", index}};
      WLA3_RETURN_IF_ERROR(WriteFileAtomic(dir + "/index.json", j.dump(1)));
    }
    std::ostringstream out;
    out << "{\"rank\": " << ctx.attempt.rank << ", \"files\": " << written
        << ", \"transitions\": " << transitions << ", \"feature_dim\": " << w->model->options().dim
        << ", \"dir\": \"" << dir << "\"}";
    return out.str();
  }
};

}  // namespace

std::unique_ptr<Stage> MakeAnnotateStage() { return std::make_unique<AnnotateStage>(); }

}  // namespace wla3::stages
