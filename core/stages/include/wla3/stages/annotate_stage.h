// The `annotate` stage: the frozen WLAM over every episode with h = 1 and no dropout
// (complete recorded transitions), writing per-step latent actions and transition
// features and the SLA targets (paper §3.1, eq. segment pooling; docs/wlam.md).
//
// For an episode of T steps there are T - 1 transitions (t, t + 1):
//   z_bar[t] = mu_{t,1}            [T-1, 32]
//   g[t]     = g_{t,1}             [T-1, dim]
//   c_seg[t] = (1 / K_t) sum_{k=0}^{K_t - 1} g[t + k],  K_t = min(segment, T - 1 - t)
//              (the paper's mean over a segment of `segment` = 30 steps with h = 1; near
//              the end of an episode the segment is cut at the last transition)
//
// Annotation file (<artifact_dir>/<episode file stem>.wlam; little-endian):
//   "WLA3ANNO" | u32 version (1) | u32 header length | header (JSON: episode, steps,
//   transitions, latent_dim, feature_dim, segment, model_config, checkpoint) |
//   f32 z_bar[T-1][32] | f32 g[T-1][dim] | f32 c_seg[T-1][dim] | u64 Hash64 of
//   everything before it.
// Files are written atomically; the stage also writes index.json listing them.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "wla3/stages/stage.h"
#include "wla3/stages/wlam_dataset.h"

namespace wla3::stages {

struct EpisodeAnnotation {
  std::string episode;  // source episode path
  int transitions = 0;  // T - 1
  int latent_dim = wlam::kLatentDim;
  int feature_dim = 0;
  int segment = 30;
  std::string model_config;
  std::vector<float> z_bar;  // transitions x latent_dim
  std::vector<float> g;      // transitions x feature_dim
  std::vector<float> c_seg;  // transitions x feature_dim
};

// Runs the frozen model over every transition (t, t + 1) of `ep` (batches of
// `batch` transitions, no tape, no dropout). REQUIRES: ep.steps >= 2.
EpisodeAnnotation AnnotateEpisode(const wlam::WlamModel& model, const WlamDataset& data,
                                  const WlamEpisode& ep, int segment, int batch = 64);

// c_seg from g as defined above (exposed for tests).
std::vector<float> SegmentMeans(const std::vector<float>& g, int transitions, int dim, int segment);

Status WriteAnnotation(const std::string& path, const EpisodeAnnotation& a);
// Corruption (bad magic, checksum, sizes) or IoError naming the file.
Expected<EpisodeAnnotation> ReadAnnotation(const std::string& path);

// Loads a WLAM checkpoint written by the wlam stage into a new arena + model.
struct LoadedWlam {
  std::unique_ptr<nn::ParameterArena> arena;
  std::unique_ptr<wlam::WlamModel> model;
};
Expected<LoadedWlam> LoadWlam(const std::string& checkpoint);

std::unique_ptr<Stage> MakeAnnotateStage();

}  // namespace wla3::stages
