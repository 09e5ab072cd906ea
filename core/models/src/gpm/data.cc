#include "wla3/models/gpm/data.h"

#include <algorithm>
#include <cmath>

#include "wla3/common/check.h"
#include "wla3/models/frame_crop.h"
#include "wla3/tensor/rng.h"

namespace wla3::models::gpm {

int PolicyEpisode::PrimarySlot() const {
  for (int s = 0; s < kNumCameraSlots; ++s) {
    if (HasCamera(s)) return s;
  }
  return 0;
}

void DeriveInterfaces(PolicyEpisode* ep) {
  const int e = ep->embodiment_index();
  if (e == 1) {  // human: latent-only, zero state
    ep->state.clear();
    ep->actions.clear();
    ep->action_steps = 0;
  } else if (e == 2 && !ep->state.empty()) {  // UMI: the next pose is the action
    const int d = NativeStateDim(ep->embodiment);
    ep->action_steps = std::max(ep->steps - 1, 0);
    ep->actions.assign(ep->state.begin() + d, ep->state.end());
  } else if (e == 0) {
    ep->action_steps = ep->actions.empty() ? 0 : ep->steps;
  }
}

void ResizeRgb(const uint8_t* src, int height, int width, int size, uint8_t* dst) {
  CropResizeRgb(src, height, width, FrameCrop{}, size, dst);
}

namespace {

struct Moments {
  std::vector<double> sum, sq;
  std::vector<int64_t> count;
  explicit Moments(int d) : sum(d, 0.0), sq(d, 0.0), count(d, 0) {}
  void Add(const float* x, int d) {
    for (int j = 0; j < d; ++j) {
      sum[j] += x[j];
      sq[j] += double(x[j]) * x[j];
      ++count[j];
    }
  }
  void Finish(int width, std::vector<float>* mean, std::vector<float>* sd) const {
    mean->assign(width, 0.0f);
    sd->assign(width, 1.0f);
    for (size_t j = 0; j < sum.size(); ++j) {
      if (count[j] == 0) continue;
      const double m = sum[j] / count[j];
      const double v = std::max(sq[j] / count[j] - m * m, 0.0);
      (*mean)[j] = static_cast<float>(m);
      (*sd)[j] = std::max(static_cast<float>(std::sqrt(v)), 1e-3f);
    }
  }
};

void LatentMoments(const std::vector<PolicyEpisode>& episodes, std::vector<float>* mean,
                   std::vector<float>* sd) {
  Moments m(kLatentDim);
  for (const PolicyEpisode& ep : episodes) {
    for (int t = 0; t < ep.transitions; ++t) m.Add(ep.latents.data() + t * kLatentDim, kLatentDim);
  }
  m.Finish(kLatentDim, mean, sd);
}

float Noise(uint64_t seed, uint64_t index) {
  // Box-Muller on two counter uniforms: element i depends only on (seed, i).
  const float u1 = std::max(tensor::CounterUniform(seed, 2 * index), 1e-7f);
  const float u2 = tensor::CounterUniform(seed, 2 * index + 1);
  return std::sqrt(-2.0f * std::log(u1)) * std::cos(6.28318530718f * u2);
}

}  // namespace

float ActionOrigin(const GpmOptions& options, int embodiment, const float* state, int j) {
  if (!options.relative_actions || state == nullptr) return 0.0f;
  return IsRelativeActionCoordinate(embodiment, j) ? state[j] : 0.0f;
}

void SetStatistics(const std::vector<PolicyEpisode>& episodes, GpmModel* model) {
  const GpmOptions& o = model->options();
  for (int e = 0; e < kNumEmbodiments; ++e) {
    const char* names[kNumEmbodiments] = {"agibot_g1", "human_hand", "umi_gripper"};
    const int ds = NativeStateDim(names[e]), da = NativeActionDim(names[e]);
    Moments s(ds), a(da);
    std::vector<float> row(static_cast<size_t>(da));
    for (const PolicyEpisode& ep : episodes) {
      if (ep.embodiment_index() != e) continue;
      if (!ep.state.empty()) {
        for (int t = 0; t < ep.steps; ++t) s.Add(ep.state.data() + t * ds, ds);
      }
      if (!o.relative_actions || ep.state.empty()) {
        for (int t = 0; t < ep.action_steps; ++t) a.Add(ep.actions.data() + t * da, da);
        continue;
      }
      // Every (t, k) pair a chunk trains on: the statistics of what the model predicts.
      for (int t = 0; t < ep.steps; ++t) {
        const float* origin = ep.state.data() + static_cast<size_t>(t) * ds;
        for (int k = 0; k < kChunkSteps && t + k < ep.action_steps; ++k) {
          const float* act = ep.actions.data() + static_cast<size_t>(t + k) * da;
          for (int j = 0; j < da; ++j)
            row[static_cast<size_t>(j)] = act[j] - ActionOrigin(o, e, origin, j);
          a.Add(row.data(), da);
        }
      }
    }
    std::vector<float> mean, sd;
    s.Finish(kPolicyStateDim, &mean, &sd);
    model->SetStateStatistics(e, mean.data(), sd.data());
    a.Finish(kActionDim, &mean, &sd);
    model->SetActionStatistics(e, mean.data(), sd.data());
  }
  std::vector<float> mean, sd;
  LatentMoments(episodes, &mean, &sd);
  model->SetLatentStatistics(mean.data(), sd.data());
  if (o.locate_object) {
    Moments obj(3);
    for (const PolicyEpisode& ep : episodes) {
      if (ep.object_position.empty()) continue;
      for (int t = 0; t < ep.steps; ++t) obj.Add(ep.object_position.data() + t * 3, 3);
    }
    obj.Finish(3, &mean, &sd);
    model->SetObjectStatistics(mean.data(), sd.data());
  }
}

void SetLatentStatistics(const std::vector<PolicyEpisode>& episodes, lacwm::LacwmModel* model) {
  std::vector<float> mean, sd;
  LatentMoments(episodes, &mean, &sd);
  model->SetLatentStatistics(mean.data(), sd.data());
}

void FrameToChw(const PolicyEpisode& ep, int slot, int t, float* dst) {
  const int S = ep.image_size;
  const uint8_t* src =
      ep.images[static_cast<size_t>(slot)].data() + static_cast<size_t>(t) * S * S * 3;
  for (int c = 0; c < 3; ++c) {
    for (int p = 0; p < S * S; ++p) dst[c * S * S + p] = src[p * 3 + c] / 255.0f;
  }
}

void FillGpmSample(const GpmModel& model, const Tokenizer& tok, const PolicyEpisode& ep, int t,
                   uint64_t seed, GpmBatch* b, int64_t i) {
  const GpmOptions& o = model.options();
  WLA3_CHECK(t >= 0 && t < ep.steps);
  WLA3_CHECK_EQ(ep.image_size, o.image_size);
  const int e = ep.embodiment_index();
  WLA3_CHECK_GE(e, 0);
  const int64_t frame = 3 * o.image_size * o.image_size;
  for (int s = 0; s < kNumCameraSlots; ++s) {
    const bool has = ep.HasCamera(s);
    b->camera_present[static_cast<size_t>(i * kNumCameraSlots + s)] = has ? 1.0f : 0.0f;
    float* dst = b->images[s].data() + i * frame;
    if (has) {
      FrameToChw(ep, s, t, dst);
    } else {
      std::fill(dst, dst + frame, 0.0f);
    }
  }
  const std::vector<int64_t> ids = tok.Encode(ep.instruction, o.max_words);
  std::copy(ids.begin(), ids.end(), b->words.begin() + i * o.max_words);

  // r_pol: the standardised native state, zero-padded; all zeros for human samples.
  float* state = b->state.data() + i * kPolicyStateDim;
  std::fill(state, state + kPolicyStateDim, 0.0f);
  const bool human = e == 1;
  const int ds = NativeStateDim(ep.embodiment), da = NativeActionDim(ep.embodiment);
  if (!human && !ep.state.empty()) {
    const float* m = model.state_mean(e);
    const float* sd = model.state_std(e);
    for (int j = 0; j < ds; ++j)
      state[j] = (ep.state[static_cast<size_t>(t * ds + j)] - m[j]) / sd[j];
  }
  const float* lm = model.latent_mean();
  const float* ls = model.latent_std();
  const float* am = model.action_mean(e);
  const float* as = model.action_std(e);
  const float* origin =
      (human || ep.state.empty()) ? nullptr : ep.state.data() + static_cast<size_t>(t) * ds;
  for (int k = 0; k < kChunkSteps; ++k) {
    const int step = t + k;
    float* z = b->latents.data() + (i * kChunkSteps + k) * kLatentDim;
    const bool has_z = step < ep.transitions;
    b->latent_mask[static_cast<size_t>(i * kChunkSteps + k)] = has_z ? 1.0f : 0.0f;
    for (int j = 0; j < kLatentDim; ++j) {
      z[j] =
          has_z ? (ep.latents[static_cast<size_t>(step * kLatentDim + j)] - lm[j]) / ls[j] : 0.0f;
    }
    float* a = b->actions.data() + (i * kChunkSteps + k) * kActionDim;
    float* am_out = b->action_mask.data() + (i * kChunkSteps + k) * kActionDim;
    const bool has_a = !human && step < ep.action_steps;
    for (int j = 0; j < kActionDim; ++j) {
      const bool valid = has_a && j < da;
      am_out[j] = valid ? 1.0f : 0.0f;
      a[j] = valid ? (ep.actions[static_cast<size_t>(step * da + j)] -
                      ActionOrigin(o, e, origin, j) - am[j]) /
                         as[j]
                   : 0.0f;
    }
  }
  float* c = b->c_seg.data() + i * o.sla_dim;
  const bool has_c = t < ep.transitions && ep.sla_dim == o.sla_dim && !ep.c_seg.empty();
  b->sla_mask[static_cast<size_t>(i)] = has_c ? 1.0f : 0.0f;
  for (int64_t j = 0; j < o.sla_dim; ++j) {
    c[j] = has_c ? ep.c_seg[static_cast<size_t>(t * o.sla_dim + j)] : 0.0f;
  }
  if (o.locate_object) {
    bool has_o = !ep.object_position.empty();
    if (has_o && o.locate_at_rest) {
      double moved2 = 0;
      for (int j = 0; j < 3; ++j) {
        const double d = ep.object_position[static_cast<size_t>(t * 3 + j)] -
                         ep.object_position[static_cast<size_t>(j)];
        moved2 += d * d;
      }
      has_o = moved2 <= static_cast<double>(kObjectRestTolerance) * kObjectRestTolerance;
    }
    b->object_mask[static_cast<size_t>(i)] = has_o ? 1.0f : 0.0f;
    const float* om = model.object_mean();
    const float* os = model.object_std();
    for (int j = 0; j < 3; ++j) {
      b->object_position[static_cast<size_t>(i * 3 + j)] =
          has_o ? (ep.object_position[static_cast<size_t>(t * 3 + j)] - om[j]) / os[j] : 0.0f;
    }
  }
  b->tau[static_cast<size_t>(i)] = tensor::CounterUniform(seed ^ 0x746175ULL, 0);
  const int64_t nw = kChunkSteps * o.chunk_width();
  for (int64_t j = 0; j < nw; ++j)
    b->noise[static_cast<size_t>(i * nw + j)] = Noise(seed, static_cast<uint64_t>(j));
}

void FillLacwmSample(const lacwm::LacwmModel& model, const Tokenizer& tok, const PolicyEpisode& ep,
                     int t, uint64_t seed, lacwm::LacwmBatch* b, int64_t i) {
  const lacwm::LacwmOptions& o = model.options();
  const int H = o.horizon;
  WLA3_CHECK(t >= 0 && t + H < ep.steps && t + H <= ep.transitions);
  WLA3_CHECK_EQ(ep.image_size, o.image_size);
  const int slot = ep.PrimarySlot();
  const int64_t frame = 3 * o.image_size * o.image_size;
  FrameToChw(ep, slot, t, b->frame.data() + i * frame);
  for (int k = 0; k < H; ++k)
    FrameToChw(ep, slot, t + 1 + k, b->future.data() + (i * H + k) * frame);
  const std::vector<int64_t> ids = tok.Encode(ep.instruction, o.max_words);
  std::copy(ids.begin(), ids.end(), b->words.begin() + i * o.max_words);
  const float* m = model.latent_mean();
  const float* sd = model.latent_std();
  for (int k = 0; k < H; ++k) {
    for (int j = 0; j < lacwm::kLatentDim; ++j) {
      b->latents[static_cast<size_t>((i * H + k) * lacwm::kLatentDim + j)] =
          (ep.latents[static_cast<size_t>((t + k) * lacwm::kLatentDim + j)] - m[j]) / sd[j];
    }
  }
  const lacwm::ConditionMode mode = lacwm::SampleConditionMode(seed, o);
  b->keep_language[static_cast<size_t>(i)] = mode.language ? 1.0f : 0.0f;
  b->keep_latent[static_cast<size_t>(i)] = mode.latent ? 1.0f : 0.0f;
  b->tau[static_cast<size_t>(i)] = tensor::CounterUniform(seed ^ 0x746175ULL, 0);
  const int64_t nw = H * o.patches() * o.feature_dim;
  for (int64_t j = 0; j < nw; ++j)
    b->noise[static_cast<size_t>(i * nw + j)] = Noise(seed, static_cast<uint64_t>(j));
}

}  // namespace wla3::models::gpm
