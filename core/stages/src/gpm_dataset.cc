#include "wla3/stages/gpm_dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

#include "family_values.h"
#include "wla3/common/check.h"
#include "wla3/common/log.h"
#include "wla3/data/episode.h"
#include "wla3/stages/annotate_stage.h"
#include "wla3/tensor/ops.h"
#include "wla3/tensor/rng.h"

namespace wla3::stages {
namespace {

// Appends `cols` columns of a T x cols array to the T x width rows of `out` at `offset`.
Status PutColumns(const data::Array<float>& a, int steps, size_t cols, int offset, int width,
                  std::vector<float>* out, const std::string& what) {
  if (a.dims.empty() || static_cast<int>(a.dims[0]) != steps || a.row_size() != cols) {
    return Status::InvalidArgument(what + ": unexpected shape");
  }
  for (int t = 0; t < steps; ++t) {
    for (size_t j = 0; j < cols; ++j) {
      (*out)[static_cast<size_t>(t * width + offset) + j] =
          a.data[static_cast<size_t>(t) * cols + j];
    }
  }
  return Status::Ok();
}

Expected<gpm::PolicyEpisode> ReadPolicyEpisode(const std::string& path, int image_size,
                                               const models::FrameCrop& head_crop) {
  WLA3_ASSIGN_OR_RETURN(data::EpisodeReader r, data::EpisodeReader::Open(path));
  gpm::PolicyEpisode ep;
  ep.path = path;
  const data::EpisodeAttributes& a = r.attributes();
  ep.embodiment = a.embodiment;
  ep.instruction = a.instruction;
  ep.task = a.task;
  ep.seed = a.seed;
  ep.success = a.success;
  ep.partial = a.partial;
  ep.takeover_step = a.takeover_step;
  ep.steps = r.num_steps();
  ep.image_size = image_size;
  const int e = ep.embodiment_index();
  if (e < 0) return Status::InvalidArgument(path + ": unknown embodiment '" + a.embodiment + "'");
  const size_t frame = static_cast<size_t>(image_size) * image_size * 3;
  for (const std::string& cam : r.Cameras()) {
    const int slot = gpm::CameraSlot(cam);
    if (slot < 0) continue;
    WLA3_ASSIGN_OR_RETURN(data::Array<uint8_t> im, r.ReadImages(cam));
    if (im.dims.size() != 4 || static_cast<int>(im.dims[0]) != ep.steps || im.dims[3] != 3) {
      return Status::InvalidArgument(path + ": camera " + cam + " has an unexpected shape");
    }
    const int h = static_cast<int>(im.dims[1]), w = static_cast<int>(im.dims[2]);
    std::vector<uint8_t>& dst = ep.images[static_cast<size_t>(slot)];
    dst.resize(frame * static_cast<size_t>(ep.steps));
    const models::FrameCrop crop = slot == 0 ? head_crop : models::FrameCrop{};
    for (int t = 0; t < ep.steps; ++t) {
      models::CropResizeRgb(im.data.data() + static_cast<size_t>(t) * h * w * 3, h, w, crop,
                            image_size, dst.data() + static_cast<size_t>(t) * frame);
    }
  }
  const int ds = gpm::NativeStateDim(ep.embodiment);
  if (e == 0) {
    WLA3_ASSIGN_OR_RETURN(data::Array<float> q, r.ReadFloat(data::kStateJointPosition));
    WLA3_ASSIGN_OR_RETURN(data::Array<float> g, r.ReadFloat(data::kStateEffectorPosition));
    WLA3_ASSIGN_OR_RETURN(data::Array<float> aq, r.ReadFloat(data::kActionJointPosition));
    WLA3_ASSIGN_OR_RETURN(data::Array<float> ag, r.ReadFloat(data::kActionEffectorPosition));
    ep.state.assign(static_cast<size_t>(ep.steps * ds), 0.0f);
    ep.actions.assign(static_cast<size_t>(ep.steps * ds), 0.0f);
    WLA3_RETURN_IF_ERROR(PutColumns(q, ep.steps, 14, 0, ds, &ep.state, path + " joint state"));
    WLA3_RETURN_IF_ERROR(PutColumns(g, ep.steps, 2, 14, ds, &ep.state, path + " gripper state"));
    WLA3_RETURN_IF_ERROR(PutColumns(aq, ep.steps, 14, 0, ds, &ep.actions, path + " joint action"));
    WLA3_RETURN_IF_ERROR(
        PutColumns(ag, ep.steps, 2, 14, ds, &ep.actions, path + " gripper action"));
  } else if (e == 2) {
    WLA3_ASSIGN_OR_RETURN(data::Array<float> g, r.ReadFloat(data::kStateEffectorPosition));
    WLA3_ASSIGN_OR_RETURN(data::Array<float> p, r.ReadFloat(data::kStateEndPosition));
    WLA3_ASSIGN_OR_RETURN(data::Array<float> o, r.ReadFloat(data::kStateEndOrientation));
    ep.state.assign(static_cast<size_t>(ep.steps * ds), 0.0f);
    WLA3_RETURN_IF_ERROR(PutColumns(g, ep.steps, 1, 0, ds, &ep.state, path + " gripper width"));
    WLA3_RETURN_IF_ERROR(PutColumns(p, ep.steps, 3, 1, ds, &ep.state, path + " tool position"));
    WLA3_RETURN_IF_ERROR(PutColumns(o, ep.steps, 4, 4, ds, &ep.state, path + " tool orientation"));
  }
  if (r.Has(data::kObjectPosition)) {
    WLA3_ASSIGN_OR_RETURN(data::Array<float> o, r.ReadFloat(data::kObjectPosition));
    ep.object_position.assign(static_cast<size_t>(ep.steps * 3), 0.0f);
    WLA3_RETURN_IF_ERROR(
        PutColumns(o, ep.steps, 3, 0, 3, &ep.object_position, path + " object position"));
  }
  gpm::DeriveInterfaces(&ep);
  return ep;
}

}  // namespace

Expected<std::vector<gpm::PolicyEpisode>> LoadPolicyEpisodes(
    const std::vector<std::string>& episodes_dirs, const std::string& annotations_dir,
    const PolicyDataOptions& options) {
  if (episodes_dirs.empty()) return Status::NotFound("no episodes folder named");
  std::vector<std::string> files;
  for (const std::string& episodes_dir : episodes_dirs) {
    std::error_code ec;
    std::vector<std::string> here;
    for (const auto& entry : std::filesystem::directory_iterator(episodes_dir, ec)) {
      if (entry.path().extension() == ".h5") here.push_back(entry.path().string());
    }
    if (ec) return Status::NotFound("episodes folder " + episodes_dir + ": " + ec.message());
    std::sort(here.begin(), here.end());
    files.insert(files.end(), here.begin(), here.end());
  }
  if (options.max_episodes > 0 && static_cast<int>(files.size()) > options.max_episodes) {
    files.resize(static_cast<size_t>(options.max_episodes));
  }
  std::vector<gpm::PolicyEpisode> out;
  int failed = 0;
  const std::set<std::string> tasks(options.tasks.begin(), options.tasks.end());
  for (const std::string& f : files) {
    WLA3_ASSIGN_OR_RETURN(gpm::PolicyEpisode ep,
                          ReadPolicyEpisode(f, options.image_size, options.head_crop));
    if (options.test_seed_mod > 0) {
      const bool held = ep.seed % options.test_seed_mod == options.test_seed_mod - 1;
      if (held != options.held_out) continue;
    }
    if (!tasks.empty() && tasks.count(ep.task) == 0) continue;
    if (options.successful_only && !ep.success && !ep.partial) {
      WLA3_LOG(kInfo, "data") << f << ": a failed demonstration (success 0), not trained on";
      ++failed;
      continue;
    }
    if (!annotations_dir.empty()) {
      const std::string a = (std::filesystem::path(annotations_dir) /
                             (std::filesystem::path(f).stem().string() + ".wlam"))
                                .string();
      if (std::filesystem::exists(a)) {
        WLA3_ASSIGN_OR_RETURN(EpisodeAnnotation ann, ReadAnnotation(a));
        if (ann.transitions != ep.steps - 1 || ann.latent_dim != gpm::kLatentDim) {
          return Status::InvalidArgument(
              "annotation " + a + " has " + std::to_string(ann.transitions) +
              " transitions of width " + std::to_string(ann.latent_dim) + " for an episode of " +
              std::to_string(ep.steps) + " steps");
        }
        ep.transitions = ann.transitions;
        ep.sla_dim = ann.feature_dim;
        ep.latents = std::move(ann.z_bar);
        ep.c_seg = std::move(ann.c_seg);
      }
    }
    out.push_back(std::move(ep));
  }
  if (out.empty()) {
    std::string where;
    for (const std::string& d : episodes_dirs) where += (where.empty() ? "" : ", ") + d;
    return Status::NotFound(
        "no episode in " + where + " matches the split and tasks asked for" +
        (failed > 0 ? " (" + std::to_string(failed) +
                          " failed demonstrations skipped; train_on_failed: true keeps them)"
                    : ""));
  }
  return out;
}

std::vector<std::string> Instructions(const std::vector<gpm::PolicyEpisode>& episodes) {
  std::vector<std::string> out;
  for (const gpm::PolicyEpisode& ep : episodes) out.push_back(ep.instruction);
  return out;
}

// ---- LAC-WM -------------------------------------------------------------------------

LacwmTrainModel::LacwmTrainModel(const std::vector<gpm::PolicyEpisode>* episodes,
                                 const lacwm::LacwmOptions& options, uint64_t seed,
                                 int64_t global_batch)
    : episodes_(episodes),
      options_(options),
      tokenizer_(gpm::Tokenizer::Parse(options.vocabulary).value()),
      seed_(seed),
      global_batch_(global_batch),
      arena_(seed),
      model_(arena_, options) {
  gpm::SetLatentStatistics(*episodes, &model_);
  for (size_t e = 0; e < episodes->size(); ++e) {
    const gpm::PolicyEpisode& ep = (*episodes)[e];
    for (int t = 0; t + options.horizon < ep.steps && t + options.horizon <= ep.transitions; ++t) {
      index_.emplace_back(static_cast<int>(e), t);
    }
  }
}

void LacwmTrainModel::Forward(int64_t step, int64_t begin, int64_t end, float* counts,
                              float* numerators) {
  counts[0] = counts[1] = numerators[0] = numerators[1] = 0.0f;
  tape_.reset();
  numerators_ = {};
  const int64_t n = end - begin;
  if (n <= 0 || index_.empty()) return;
  lacwm::LacwmBatch b(options_, n);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t k = begin + i;
    const auto [e, t] =
        index_[tensor::HashCounter(seed_, static_cast<uint64_t>(step * global_batch_ + k)) %
               index_.size()];
    gpm::FillLacwmSample(model_, tokenizer_, (*episodes_)[static_cast<size_t>(e)], t,
                         SampleSeed(seed_, step, k), &b, i);
  }
  tape_ = std::make_unique<tensor::Tape>();
  lacwm::LacwmLossSums l = lacwm::LacwmLosses(model_.Forward(b), options_);
  numerators_ = {l.velocity, l.temporal};
  counts[0] = static_cast<float>(l.count_velocity);
  counts[1] = static_cast<float>(l.count_temporal);
  numerators[0] = l.velocity.item();
  numerators[1] = l.temporal.item();
}

void LacwmTrainModel::Backward(const float* weights) {
  if (!tape_) return;
  tensor::Tensor loss = tensor::Add(tensor::Scale(numerators_[0], weights[0]),
                                    tensor::Scale(numerators_[1], weights[1]));
  tape_->Backward(loss);
  tape_.reset();
  numerators_ = {};
}

LacwmEvaluation EvaluateLacwm(const lacwm::LacwmModel& model,
                              const std::vector<gpm::PolicyEpisode>& episodes, int stride,
                              int flow_steps, uint64_t seed) {
  tensor::NoGradGuard no_grad;
  const lacwm::LacwmOptions& o = model.options();
  const gpm::Tokenizer tok = gpm::Tokenizer::Parse(o.vocabulary).value();
  std::vector<std::pair<int, int>> items;
  for (size_t e = 0; e < episodes.size(); ++e) {
    const gpm::PolicyEpisode& ep = episodes[e];
    for (int t = 0; t + o.horizon < ep.steps && t + o.horizon <= ep.transitions;
         t += std::max(stride, 1)) {
      items.emplace_back(static_cast<int>(e), t);
    }
  }
  LacwmEvaluation ev;
  ev.samples = static_cast<int64_t>(items.size());
  if (items.empty()) return ev;
  const int64_t chunk = 16, S = o.image_size, H = o.horizon, P = o.patches(), F = o.feature_dim;
  double sums[5] = {0, 0, 0, 0, 0};
  for (size_t begin = 0; begin < items.size(); begin += chunk) {
    const int64_t n = std::min<int64_t>(chunk, static_cast<int64_t>(items.size() - begin));
    lacwm::LacwmBatch b(o, n);
    for (int64_t i = 0; i < n; ++i) {
      const auto [e, t] = items[begin + static_cast<size_t>(i)];
      gpm::FillLacwmSample(model, tok, episodes[static_cast<size_t>(e)], t,
                           tensor::HashCounter(seed, begin + static_cast<size_t>(i)), &b, i);
    }
    tensor::Tensor y = tensor::Reshape(
        model.VisualFeatures(tensor::Tensor::FromVector({n * H, 3, S, S}, b.future)),
        {n, H * P, F});
    sums[4] += tensor::SumAll(tensor::Square(y)).item();
    const bool modes[4][2] = {{true, true}, {false, true}, {true, false}, {false, false}};
    for (int m = 0; m < 4; ++m) {
      std::fill(b.keep_language.begin(), b.keep_language.end(), modes[m][0] ? 1.0f : 0.0f);
      std::fill(b.keep_latent.begin(), b.keep_latent.end(), modes[m][1] ? 1.0f : 0.0f);
      tensor::Tensor x = tensor::Tensor::FromVector({n, H * P, F}, b.noise).Clone();
      const float dt = 1.0f / static_cast<float>(flow_steps);
      for (int s = 0; s < flow_steps; ++s) {
        std::fill(b.tau.begin(), b.tau.end(), static_cast<float>(s) * dt);
        x = tensor::Add(x, tensor::Scale(model.Velocity(b, x), dt));
      }
      sums[m] += tensor::SumAll(tensor::Square(tensor::Sub(x, y))).item();
    }
  }
  const double count = static_cast<double>(items.size()) * H * P * F;
  ev.mse_latent_and_language = sums[0] / count;
  ev.mse_latent = sums[1] / count;
  ev.mse_language = sums[2] / count;
  ev.mse_observation = sums[3] / count;
  ev.mse_zero = sums[4] / count;
  return ev;
}

// ---- GPM ----------------------------------------------------------------------------

Expected<FamilyWeights> ParseFamilyWeights(const std::string& text) {
  FamilyWeights out;
  if (text.empty()) return out;
  WLA3_ASSIGN_OR_RETURN(const FamilyValues values, ParseFamilyValues(text, "family_weights"));
  double total = 0;
  for (const std::optional<double>& v : values) {
    out.weight.push_back(v.value_or(0.0));
    total += out.weight.back();
  }
  if (total <= 0) return Status::InvalidArgument("family_weights: every weight is 0");
  return out;
}

Status GpmTrainModel::CheckFamilyWeights(const std::vector<gpm::PolicyEpisode>& episodes,
                                         const FamilyWeights& weights) {
  if (weights.empty()) return Status::Ok();
  for (const gpm::PolicyEpisode& ep : episodes) {
    const int f = ep.embodiment_index();
    if (f >= 0 && ep.steps > 0 && weights.weight[static_cast<size_t>(f)] > 0) return Status::Ok();
  }
  return Status::FailedPrecondition(
      "family_weights: no family with a positive weight has episodes in the data");
}

Status GpmSampling::Validate(int64_t image_size) const {
  if (shift_px < 0 || 2 * static_cast<int64_t>(shift_px) >= image_size) {
    return Status::InvalidArgument("augment_shift " + std::to_string(shift_px) +
                                   " must be in [0, image_size / 2) for " +
                                   std::to_string(image_size) + " px frames");
  }
  if (!(colour_jitter >= 0.0f && colour_jitter <= 1.0f)) {
    return Status::InvalidArgument("augment_colour must be in [0, 1]");
  }
  if (!(brightness_jitter >= 0.0f && brightness_jitter <= 1.0f)) {
    return Status::InvalidArgument("augment_brightness must be in [0, 1]");
  }
  if (!(takeover_share < 0 || (takeover_share >= 0 && takeover_share <= 1))) {
    return Status::InvalidArgument("takeover_share must be in [0, 1], or -1 for no split");
  }
  return Status::Ok();
}

Expected<GpmSampling> ReadGpmSampling(const jobs::StageOptions& options,
                                      const std::vector<gpm::PolicyEpisode>& episodes,
                                      int64_t image_size, const std::string& stage) {
  GpmSampling sampling;
  Expected<FamilyWeights> weights = ParseFamilyWeights(options.GetString("family_weights"));
  if (!weights.ok()) return weights.status().WithContext(stage);
  sampling.family_weights = std::move(*weights);
  WLA3_RETURN_IF_ERROR(
      GpmTrainModel::CheckFamilyWeights(episodes, sampling.family_weights).WithContext(stage));
  sampling.shift_px = static_cast<int>(options.GetInt("augment_shift"));
  sampling.colour_jitter = static_cast<float>(options.GetFloat("augment_colour"));
  sampling.brightness_jitter = static_cast<float>(options.GetFloat("augment_brightness"));
  sampling.takeover_share = options.GetFloat("takeover_share");
  WLA3_RETURN_IF_ERROR(sampling.Validate(image_size).WithContext(stage));
  if (sampling.takeover_share >= 0) {
    int takeovers = 0, drawable_demos = 0;
    const FamilyWeights& fw = sampling.family_weights;
    for (const gpm::PolicyEpisode& ep : episodes) {
      const int f = ep.embodiment_index();
      if (ep.takeover_step > 0)
        ++takeovers;
      else if (ep.steps > 0 && (fw.empty() || (f >= 0 && fw.weight[static_cast<size_t>(f)] > 0)))
        ++drawable_demos;
    }
    if (sampling.takeover_share > 0 && takeovers == 0)
      return Status::FailedPrecondition(stage + ": takeover_share " +
                                        std::to_string(sampling.takeover_share) +
                                        " but no episode of the data is an expert takeover");
    if (sampling.takeover_share < 1 && drawable_demos == 0)
      return Status::FailedPrecondition(
          stage + ": takeover_share " + std::to_string(sampling.takeover_share) +
          " but no demonstration (an episode that is not a takeover, of a family with a "
          "positive weight) is left for the rest of the batch");
  }
  return sampling;
}

void AugmentGpmSample(const GpmSampling& sampling, uint64_t seed, int64_t size,
                      gpm::GpmBatch* batch, int64_t i) {
  const float c = sampling.colour_jitter, b = sampling.brightness_jitter;
  const int r = sampling.shift_px;
  if (r == 0 && c == 0.0f && b == 0.0f) return;
  const uint64_t s = seed ^ 0x6175676d656e74ULL;  // "augment": draws of their own
  float gain[3] = {1, 1, 1}, offset = 0;
  if (c > 0.0f) {
    for (int ch = 0; ch < 3; ++ch) gain[ch] = 1.0f + c * (2 * tensor::CounterUniform(s, ch) - 1);
    offset = 0.5f * c * (2 * tensor::CounterUniform(s, 3) - 1);
  }
  if (b > 0.0f) {
    const float light = 1.0f + b * (2 * tensor::CounterUniform(s, 4) - 1);
    for (float& g : gain) g *= light;
    offset *= light;
  }
  const size_t plane = static_cast<size_t>(size * size);
  std::vector<float> src(plane);
  for (int slot = 0; slot < gpm::kNumCameraSlots; ++slot) {
    if (batch->camera_present[static_cast<size_t>(i * gpm::kNumCameraSlots + slot)] == 0.0f)
      continue;
    int dx = 0, dy = 0;
    if (r > 0) {
      const uint64_t k = 8 + 2 * static_cast<uint64_t>(slot);
      dx = static_cast<int>(tensor::HashCounter(s, k) % static_cast<uint64_t>(2 * r + 1)) - r;
      dy = static_cast<int>(tensor::HashCounter(s, k + 1) % static_cast<uint64_t>(2 * r + 1)) - r;
    }
    float* img =
        batch->images[static_cast<size_t>(slot)].data() + static_cast<size_t>(i) * 3 * plane;
    for (int ch = 0; ch < 3; ++ch) {
      float* p = img + static_cast<size_t>(ch) * plane;
      std::copy(p, p + plane, src.begin());
      for (int64_t y = 0; y < size; ++y) {
        const int64_t sy = std::clamp<int64_t>(y - dy, 0, size - 1);
        for (int64_t x = 0; x < size; ++x) {
          const int64_t sx = std::clamp<int64_t>(x - dx, 0, size - 1);
          const float v = src[static_cast<size_t>(sy * size + sx)];
          p[y * size + x] = std::clamp(gain[ch] * v + offset, 0.0f, 1.0f);
        }
      }
    }
  }
}

GpmTrainModel::GpmTrainModel(const std::vector<gpm::PolicyEpisode>* episodes,
                             const gpm::GpmModel* model, nn::ParameterArena* arena, uint64_t seed,
                             int64_t global_batch, GpmSampling sampling)
    : episodes_(episodes),
      model_(model),
      arena_(arena),
      tokenizer_(gpm::Tokenizer::Parse(model->options().vocabulary).value()),
      seed_(seed),
      global_batch_(global_batch),
      by_family_(!sampling.family_weights.empty()),
      sampling_(std::move(sampling)) {
  const FamilyWeights& weights = sampling_.family_weights;
  WLA3_CHECK(CheckFamilyWeights(*episodes, weights).ok()) << "GpmTrainModel: family weights";
  WLA3_CHECK(sampling_.Validate(model->options().image_size).ok()) << "GpmTrainModel: sampling";
  const bool split = sampling_.takeover_share >= 0;
  for (size_t e = 0; e < episodes->size(); ++e) {
    const int f = (*episodes)[e].embodiment_index();
    const bool takeover = split && (*episodes)[e].takeover_step > 0;
    for (int t = 0; t < (*episodes)[e].steps; ++t) {
      index_.emplace_back(static_cast<int>(e), t);
      if (takeover) {
        takeover_index_.emplace_back(e, t);
        continue;
      }
      if (split) demo_index_.emplace_back(e, t);
      if (by_family_ && f >= 0) family_index_[static_cast<size_t>(f)].emplace_back(e, t);
    }
  }
  if (!by_family_) return;
  double total = 0;
  for (int f = 0; f < gpm::kNumEmbodiments; ++f) {
    if (!family_index_[f].empty()) total += weights.weight[static_cast<size_t>(f)];
    family_cumulative_[f] = total;
  }
  for (double& c : family_cumulative_) c /= total;
}

std::pair<int, int> GpmTrainModel::Candidate(int64_t step, int64_t k) const {
  const uint64_t counter = static_cast<uint64_t>(step * global_batch_ + k);
  const uint64_t h = tensor::HashCounter(seed_, counter);
  if (sampling_.takeover_share >= 0 && !takeover_index_.empty()) {
    // Takeover or not from a third counter hash, independent of the draws below.
    const uint64_t ht = tensor::HashCounter(seed_ ^ 0x7461'6b65'6f76'6572ULL, counter);
    const double ut = static_cast<double>(ht >> 11) * 0x1.0p-53;
    if (ut < sampling_.takeover_share || demo_index_.empty())
      return takeover_index_[h % takeover_index_.size()];
    if (!by_family_) return demo_index_[h % demo_index_.size()];
  }
  if (!by_family_) return index_[h % index_.size()];
  // The family from the top 53 bits as a uniform in [0, 1), the step within it from a
  // second counter hash, so the two draws are independent.
  const double u = static_cast<double>(h >> 11) * 0x1.0p-53;
  int f = 0;
  while (f + 1 < gpm::kNumEmbodiments && (u >= family_cumulative_[f] || family_index_[f].empty()))
    ++f;
  const std::vector<std::pair<int, int>>& in = family_index_[f];
  return in[tensor::HashCounter(seed_ ^ 0x9e3779b97f4a7c15ULL, counter) % in.size()];
}

void GpmTrainModel::Forward(int64_t step, int64_t begin, int64_t end, float* counts,
                            float* numerators) {
  for (int b = 0; b < gpm::kNumBranches; ++b) counts[b] = numerators[b] = 0.0f;
  tape_.reset();
  numerators_ = {};
  const int64_t n = end - begin;
  if (n <= 0 || index_.empty()) return;
  gpm::GpmBatch batch(model_->options(), n);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t k = begin + i;
    const auto [e, t] = Candidate(step, k);
    const uint64_t sample_seed = SampleSeed(seed_, step, k);
    gpm::FillGpmSample(*model_, tokenizer_, (*episodes_)[static_cast<size_t>(e)], t, sample_seed,
                       &batch, i);
    AugmentGpmSample(sampling_, sample_seed, model_->options().image_size, &batch, i);
  }
  tape_ = std::make_unique<tensor::Tape>();
  gpm::GpmLossSums l = gpm::GpmLosses(model_->options(), batch, model_->Forward(batch));
  for (int b = 0; b < gpm::kNumBranches; ++b) {
    if (!l.branch[b].numerator.defined()) continue;
    numerators_[b] = l.branch[b].numerator;
    counts[b] = static_cast<float>(l.branch[b].count);
    numerators[b] = l.branch[b].numerator.item();
  }
}

void GpmTrainModel::Backward(const float* weights) {
  if (!tape_) return;
  tensor::Tensor loss;
  for (int b = 0; b < gpm::kNumBranches; ++b) {
    if (!numerators_[b].defined() || weights[b] == 0.0f) continue;
    tensor::Tensor term = tensor::Scale(numerators_[b], weights[b]);
    loss = loss.defined() ? tensor::Add(loss, term) : term;
  }
  if (loss.defined() && loss.requires_grad()) tape_->Backward(loss);
  tape_.reset();
  numerators_ = {};
}

}  // namespace wla3::stages
