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
// Annotation files (the format, WriteAnnotation, ReadAnnotation) are core/data's
// (wla3/data/annotation.h); the stage writes one per episode and index.json listing them.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "wla3/data/annotation.h"
#include "wla3/stages/stage.h"
#include "wla3/stages/wlam_dataset.h"

namespace wla3::stages {

using data::EpisodeAnnotation;
using data::ReadAnnotation;
using data::WriteAnnotation;

// Runs the frozen model over every transition (t, t + 1) of `ep` (batches of
// `batch` transitions, no tape, no dropout). REQUIRES: ep.steps >= 2.
EpisodeAnnotation AnnotateEpisode(const wlam::WlamModel& model, const WlamDataset& data,
                                  const WlamEpisode& ep, int segment, int batch = 64);

// c_seg from g as defined above (exposed for tests).
std::vector<float> SegmentMeans(const std::vector<float>& g, int transitions, int dim, int segment);

// Loads a WLAM checkpoint written by the wlam stage into a new arena + model.
struct LoadedWlam {
  std::unique_ptr<nn::ParameterArena> arena;
  std::unique_ptr<wlam::WlamModel> model;
};
Expected<LoadedWlam> LoadWlam(const std::string& checkpoint);

std::unique_ptr<Stage> MakeAnnotateStage();

}  // namespace wla3::stages
