#include "wla3/stages/wlam_dataset.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "wla3/common/check.h"
#include "wla3/models/wlam/flow.h"
#include "wla3/stages/probe_split.h"

namespace wla3::stages {

namespace {

constexpr float kFlowQuantum = 1.0f / 256.0f;  // px per stored unit

// Copies `cols` floats of every row of `a` into dims [offset, offset + cols) of the
// steps x 32 state.
Status PutState(const data::Array<float>& a, int steps, size_t cols, int offset,
                std::vector<float>* state, std::vector<float>* dims) {
  if (a.dims.empty() || static_cast<int>(a.dims[0]) != steps || a.row_size() != cols)
    return Status::InvalidArgument("state stream of unexpected shape");
  for (int t = 0; t < steps; ++t)
    for (size_t j = 0; j < cols; ++j)
      (*state)[static_cast<size_t>(t) * wlam::kStateDim + offset + j] = a.data[t * cols + j];
  for (size_t j = 0; j < cols; ++j) (*dims)[offset + j] = 1.0f;
  return Status::Ok();
}

}  // namespace

wlam::StreamMask WlamEpisode::Streams(const wlam::WlamOptions& options) const {
  wlam::StreamMask m;
  for (int s = 0; s < wlam::kNumCameraSlots; ++s)
    m.camera[s] = HasCamera(s) && options.CameraUsed(s);
  m.state = HasState() && options.StateUsed();
  return m;
}

Expected<WlamEpisode> ReadWlamEpisode(const std::string& path) {
  WLA3_ASSIGN_OR_RETURN(data::EpisodeReader r, data::EpisodeReader::Open(path));
  WlamEpisode ep;
  ep.path = path;
  ep.attrs = r.attributes();
  ep.steps = r.num_steps();
  ep.profile = wlam::EmbodimentIndex(ep.attrs.embodiment);
  if (ep.profile < 0)
    return Status::InvalidArgument(path + ": unknown embodiment profile '" + ep.attrs.embodiment +
                                   "'");
  for (const std::string& cam : r.Cameras()) {
    const int slot = wlam::CameraSlot(cam);
    if (slot < 0) return Status::InvalidArgument(path + ": camera '" + cam + "' has no WLAM slot");
    WLA3_ASSIGN_OR_RETURN(data::Array<uint8_t> img, r.ReadImages(cam));
    if (img.dims.size() != 4 || img.dims[1] != img.dims[2] || img.dims[3] != 3)
      return Status::InvalidArgument(path + ": camera " + cam + " frames are not square RGB");
    ep.images[slot] = std::move(img.data);
  }
  for (const std::string& cam : r.DepthCameras()) {
    const int slot = wlam::CameraSlot(cam);
    if (slot < 0) continue;
    WLA3_ASSIGN_OR_RETURN(data::Array<uint16_t> d, r.ReadDepth(cam));
    ep.depth[slot] = std::move(d.data);
  }
  const std::string& family = ep.attrs.family;
  if (family == "g1" || family == "umi") {
    ep.state.assign(static_cast<size_t>(ep.steps) * wlam::kStateDim, 0.0f);
    ep.state_dims.assign(wlam::kStateDim, 0.0f);
    struct Part {
      const char* key;
      size_t cols;
      int offset;
    };
    std::vector<Part> parts;
    if (family == "g1") {
      parts = {{data::kStateJointPosition, 14, 0},
               {data::kStateEffectorPosition, 2, 14},
               {data::kStateEndPosition, 6, 16}};
    } else {
      parts = {{data::kStateEffectorPosition, 1, 22},
               {data::kStateEndPosition, 3, 23},
               {data::kStateEndOrientation, 4, 26}};
    }
    for (const Part& p : parts) {
      WLA3_ASSIGN_OR_RETURN(data::Array<float> a, r.ReadFloat(p.key));
      Status s = PutState(a, ep.steps, p.cols, p.offset, &ep.state, &ep.state_dims);
      if (!s.ok()) return s.WithContext(path + ": " + p.key);
    }
  }
  if (family == "g1") {
    WLA3_ASSIGN_OR_RETURN(data::Array<float> aj, r.ReadFloat(data::kActionJointPosition));
    WLA3_ASSIGN_OR_RETURN(data::Array<float> ae, r.ReadFloat(data::kActionEffectorPosition));
    WLA3_ASSIGN_OR_RETURN(data::Array<float> sj, r.ReadFloat(data::kStateJointPosition));
    WLA3_ASSIGN_OR_RETURN(data::Array<float> se, r.ReadFloat(data::kStateEffectorPosition));
    ep.action_change.resize(static_cast<size_t>(ep.steps) * kProbeActionDim);
    for (int t = 0; t < ep.steps; ++t) {
      for (int j = 0; j < 14; ++j)
        ep.action_change[t * kProbeActionDim + j] = aj.data[t * 14 + j] - sj.data[t * 14 + j];
      for (int j = 0; j < 2; ++j)
        ep.action_change[t * kProbeActionDim + 14 + j] = ae.data[t * 2 + j] - se.data[t * 2 + j];
    }
  }
  if (r.Has(data::kPrimitiveLabel)) {
    WLA3_ASSIGN_OR_RETURN(data::Array<uint8_t> labels, r.ReadPrimitives());
    ep.labels = std::move(labels.data);
  }
  return ep;
}

Expected<WlamDataset> WlamDataset::Load(const std::string& dir, const WlamDatasetOptions& options) {
  std::vector<std::string> paths;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    if (entry.path().extension() == ".h5") paths.push_back(entry.path().string());
  }
  if (ec) return Status::NotFound("episode folder " + dir + ": " + ec.message());
  std::sort(paths.begin(), paths.end());
  std::vector<WlamEpisode> episodes;
  int image_size = 0, held_out = 0;
  for (const std::string& path : paths) {
    if (options.max_episodes > 0 && static_cast<int>(episodes.size()) >= options.max_episodes)
      break;
    WLA3_ASSIGN_OR_RETURN(data::EpisodeReader r, data::EpisodeReader::Open(path));
    const std::string family = r.attributes().family;
    if (!options.families.empty() && std::find(options.families.begin(), options.families.end(),
                                               family) == options.families.end())
      continue;
    if (options.whole_only && r.attributes().partial) continue;
    if (options.exclude_probe_test_mod > 0 &&
        ProbeSplitOf(r.attributes().seed, options.exclude_probe_test_mod) == ProbeSplit::kTest) {
      ++held_out;
      continue;
    }
    WLA3_ASSIGN_OR_RETURN(WlamEpisode ep, ReadWlamEpisode(path));
    for (const std::string& cam : r.Cameras()) {
      WLA3_ASSIGN_OR_RETURN(std::vector<size_t> shape,
                            r.Shape(std::string(data::kImagesGroup) + "/" + cam));
      const int size = static_cast<int>(shape[1]);
      if (image_size == 0) image_size = size;
      if (size != image_size)
        return Status::InvalidArgument(path + ": frames of " + std::to_string(size) +
                                       " px, other episodes " + std::to_string(image_size) +
                                       " px (record every episode with one --size)");
    }
    episodes.push_back(std::move(ep));
  }
  if (episodes.empty())
    return Status::NotFound("no episodes (*.h5) in " + dir +
                            (held_out > 0 ? " but the " + std::to_string(held_out) +
                                                " held out as the probe's test episodes"
                                          : std::string()));
  WLA3_ASSIGN_OR_RETURN(WlamDataset ds, FromEpisodes(std::move(episodes), image_size, options));
  ds.held_out_ = held_out;
  return ds;
}

Expected<WlamDataset> WlamDataset::FromEpisodes(std::vector<WlamEpisode> episodes, int image_size,
                                                const WlamDatasetOptions& options) {
  WlamDataset ds;
  ds.options_ = options;
  ds.image_size_ = image_size;
  ds.episodes_ = std::move(episodes);
  WLA3_RETURN_IF_ERROR(ds.Finish());
  return ds;
}

Status WlamDataset::Finish() {
  const int h = options_.flow_h, size = image_size_;
  const size_t frame = static_cast<size_t>(size) * size;
  for (WlamEpisode& ep : episodes_) {
    for (int s = 0; s < wlam::kNumCameraSlots; ++s) {
      if (ep.HasCamera(s) && ep.images[s].size() != static_cast<size_t>(ep.steps) * frame * 3)
        return Status::InvalidArgument(ep.path + ": camera stream of unexpected size");
      if (h <= 0 || !ep.HasCamera(s) || ep.steps <= h) continue;
      const int pairs = ep.steps - h;
      ep.flow[s].resize(static_cast<size_t>(pairs) * frame * 2);
      const uint8_t* img = ep.images[s].data();
      int16_t* out = ep.flow[s].data();
      // Targets are computed once per dataset, in parallel over the pairs (DIS itself
      // runs single-threaded per pair and is deterministic).
#pragma omp parallel for schedule(dynamic, 8)
      for (int t = 0; t < pairs; ++t) {
        std::vector<float> f =
            wlam::DisFlow(img + t * frame * 3, img + (t + h) * frame * 3, size, size);
        for (size_t k = 0; k < f.size(); ++k) {
          const float q = std::round(f[k] / kFlowQuantum);
          out[t * frame * 2 + k] = static_cast<int16_t>(std::clamp(q, -32767.0f, 32767.0f));
        }
      }
    }
  }
  return Status::Ok();
}

void WlamDataset::StateStatistics(float* mean, float* std) const {
  std::array<double, wlam::kStateDim> sum{}, sq{}, count{};
  for (const WlamEpisode& ep : episodes_) {
    if (!ep.HasState()) continue;
    for (int t = 0; t < ep.steps; ++t)
      for (int j = 0; j < wlam::kStateDim; ++j) {
        if (ep.state_dims[j] == 0) continue;
        const double x = ep.state[t * wlam::kStateDim + j];
        sum[j] += x, sq[j] += x * x, count[j] += 1;
      }
  }
  for (int j = 0; j < wlam::kStateDim; ++j) {
    if (count[j] == 0) {
      mean[j] = 0.0f, std[j] = 1.0f;
      continue;
    }
    const double m = sum[j] / count[j];
    mean[j] = static_cast<float>(m);
    std[j] = static_cast<float>(std::max(1e-3, std::sqrt(std::max(0.0, sq[j] / count[j] - m * m))));
  }
}

void WlamDataset::StateChangeStatistics(int h, const float* state_std, float* change_std) const {
  WLA3_CHECK(h >= 1) << "StateChangeStatistics: h " << h;
  std::array<double, wlam::kStateDim> sq{}, count{};
  for (const WlamEpisode& ep : episodes_) {
    if (!ep.HasState()) continue;
    for (int t = 0; t + h < ep.steps; ++t)
      for (int j = 0; j < wlam::kStateDim; ++j) {
        if (ep.state_dims[j] == 0) continue;
        const double d =
            ep.state[(t + h) * wlam::kStateDim + j] - ep.state[t * wlam::kStateDim + j];
        sq[j] += d * d, count[j] += 1;
      }
  }
  for (int j = 0; j < wlam::kStateDim; ++j)
    change_std[j] = count[j] == 0 ? 1.0f
                                  : static_cast<float>(std::max(0.01 * double(state_std[j]),
                                                                std::sqrt(sq[j] / count[j])));
}

namespace {

// The flow of one pair (HW2, 1/256 px) averaged over each patch x patch patch, in px:
// out[(py * grid + px) * 2 + c].
void PatchMeanFlow(const int16_t* q, int size, int patch, float* out) {
  const int grid = size / patch;
  std::fill(out, out + grid * grid * 2, 0.0f);
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const int cell = (y / patch) * grid + x / patch;
      out[cell * 2] += q[(y * size + x) * 2];
      out[cell * 2 + 1] += q[(y * size + x) * 2 + 1];
    }
  const float scale = kFlowQuantum / static_cast<float>(patch * patch);
  for (int k = 0; k < grid * grid * 2; ++k) out[k] *= scale;
}

}  // namespace

void WlamDataset::FlowPatchStatistics(int patch, float* rms) const {
  WLA3_CHECK(options_.flow_h > 0 && patch > 0 && image_size_ % patch == 0)
      << "FlowPatchStatistics: flow_h " << options_.flow_h << ", patch " << patch;
  std::array<double, wlam::kNumFlowPatchStats> sq{}, count{};
  const int grid = image_size_ / patch;
  const size_t frame = static_cast<size_t>(image_size_) * image_size_;
  std::vector<float> mean(static_cast<size_t>(grid * grid * 2));
  for (const WlamEpisode& ep : episodes_) {
    for (int s = 0; s < wlam::kNumCameraSlots; ++s) {
      if (ep.flow[s].empty()) continue;
      const size_t pairs = ep.flow[s].size() / (frame * 2);
      const int c = wlam::FlowPatchStatIndex(ep.profile, s);
      for (size_t t = 0; t < pairs; ++t) {
        PatchMeanFlow(ep.flow[s].data() + t * frame * 2, image_size_, patch, mean.data());
        for (float v : mean) sq[c] += double(v) * v;
        count[c] += static_cast<double>(mean.size());
      }
    }
  }
  for (int c = 0; c < wlam::kNumFlowPatchStats; ++c)
    rms[c] = count[c] == 0 ? 1.0f : static_cast<float>(std::max(1e-3, std::sqrt(sq[c] / count[c])));
}

void WlamDataset::Fill(const WlamEpisode& ep, int t, int h, const wlam::WlamModel& model,
                       wlam::TransitionBatch* b, int64_t i) const {
  WLA3_CHECK(t >= 0 && t + h < ep.steps && h >= 0)
      << "transition (" << t << ", " << t + h << ") of " << ep.steps << " steps";
  WLA3_CHECK(b->image_size == image_size_) << "batch and dataset frame sizes differ";
  const size_t frame = static_cast<size_t>(image_size_) * image_size_;
  const bool flow = h == options_.flow_h && h > 0;
  for (int s = 0; s < wlam::kNumCameraSlots; ++s) {
    float* x0 = b->image0[s].data() + i * 3 * frame;
    float* x1 = b->image1[s].data() + i * 3 * frame;
    float* d1 = b->depth1[s].data() + i * frame;
    float* f = b->flow[s].data() + i * 2 * frame;
    const size_t cells = static_cast<size_t>(model.options().patches_per_camera()) * 2;
    float* fp = b->flow_patch[s].data() + i * cells;
    const bool has = ep.HasCamera(s);
    b->camera_recorded[s][i] = has ? 1.0f : 0.0f;
    b->depth_recorded[s][i] = has && !ep.depth[s].empty() ? 1.0f : 0.0f;
    b->flow_recorded[s][i] = has && flow ? 1.0f : 0.0f;
    if (!has) {
      std::fill(x0, x0 + 3 * frame, 0.0f), std::fill(x1, x1 + 3 * frame, 0.0f);
      std::fill(d1, d1 + frame, 0.0f), std::fill(f, f + 2 * frame, 0.0f);
      std::fill(fp, fp + cells, 0.0f);
      continue;
    }
    // HWC uint8 -> CHW in [0, 1].
    const uint8_t* a = ep.images[s].data() + static_cast<size_t>(t) * frame * 3;
    const uint8_t* c = ep.images[s].data() + static_cast<size_t>(t + h) * frame * 3;
    for (size_t p = 0; p < frame; ++p)
      for (int ch = 0; ch < 3; ++ch) {
        x0[ch * frame + p] = a[p * 3 + ch] * (1.0f / 255.0f);
        x1[ch * frame + p] = c[p * 3 + ch] * (1.0f / 255.0f);
      }
    if (!ep.depth[s].empty()) {
      const uint16_t* d = ep.depth[s].data() + static_cast<size_t>(t + h) * frame;
      for (size_t p = 0; p < frame; ++p) d1[p] = d[p] * 1e-3f;  // mm -> m
    } else {
      std::fill(d1, d1 + frame, 0.0f);
    }
    if (flow) {
      // Stored HW2 -> CHW (dx plane, dy plane), in kFlowUnitPixels.
      const int16_t* q = ep.flow[s].data() + static_cast<size_t>(t) * frame * 2;
      const float scale = kFlowQuantum / wlam::kFlowUnitPixels;
      for (size_t p = 0; p < frame; ++p) {
        f[p] = q[p * 2] * scale;
        f[frame + p] = q[p * 2 + 1] * scale;
      }
      PatchMeanFlow(q, image_size_, static_cast<int>(model.options().patch), fp);
      const float rms = model.flow_patch_rms()[wlam::FlowPatchStatIndex(ep.profile, s)];
      for (size_t k = 0; k < cells; ++k) fp[k] /= rms;
    } else {
      std::fill(f, f + 2 * frame, 0.0f), std::fill(fp, fp + cells, 0.0f);
    }
  }
  float* s0 = b->state0.data() + i * wlam::kStateDim;
  float* s1 = b->state1.data() + i * wlam::kStateDim;
  float* dims = b->state_dims.data() + i * wlam::kStateDim;
  float* change = b->state_change.data() + i * wlam::kStateDim;
  const float* change_sd = model.state_change_std(h);
  b->state_recorded[i] = ep.HasState() ? 1.0f : 0.0f;
  const float* mean = model.state_mean();
  const float* sd = model.state_std();
  for (int j = 0; j < wlam::kStateDim; ++j) {
    const bool on = ep.HasState() && ep.state_dims[j] != 0;
    dims[j] = on ? 1.0f : 0.0f;
    s0[j] = on ? (ep.state[t * wlam::kStateDim + j] - mean[j]) / sd[j] : 0.0f;
    s1[j] = on ? (ep.state[(t + h) * wlam::kStateDim + j] - mean[j]) / sd[j] : 0.0f;
    change[j] = on ? (ep.state[(t + h) * wlam::kStateDim + j] - ep.state[t * wlam::kStateDim + j]) /
                         change_sd[j]
                   : 0.0f;
  }
  b->profile[i] = ep.profile;
  const wlam::WlamOptions& o = model.options();
  for (int s = 0; s < wlam::kNumCameraSlots; ++s)
    b->camera_input[s][i] = o.CameraUsed(s) ? b->camera_recorded[s][i] : 0.0f;
  b->state_input[i] = o.StateUsed() ? b->state_recorded[i] : 0.0f;
}

}  // namespace wla3::stages
