// Annotation files: what the `annotate` stage writes for each episode (per-transition
// latent actions and transition features from the frozen WLAM, and their segment means)
// and what gpm_mid, gpm_post and the probes read (docs/wlam.md).
//
// Format (<artifact_dir>/<episode file stem>.wlam; little-endian):
//   "WLA3ANNO" | u32 version (1) | u32 header length | header (JSON object: episode,
//   transitions, latent_dim, feature_dim, segment, model_config) |
//   f32 z_bar[transitions][latent_dim] | f32 g[transitions][feature_dim] |
//   f32 c_seg[transitions][feature_dim] | u64 Hash64 of everything before it.
//
//   WLA3_RETURN_IF_ERROR(data::WriteAnnotation(dir + "/ep.wlam", a));   // atomic
//   WLA3_ASSIGN_OR_RETURN(data::EpisodeAnnotation a, data::ReadAnnotation(path));
#pragma once

#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::data {

// Bounds a reader accepts, so that a header cannot ask for more memory than any real
// annotation holds (an episode of a day at 30 Hz; the widest WLAM feature).
inline constexpr int kMaxAnnotationTransitions = 30 * 60 * 60 * 24;
inline constexpr int kMaxAnnotationDim = 4096;

struct EpisodeAnnotation {
  std::string episode;  // source episode path
  int transitions = 0;  // T - 1
  int latent_dim = 0;   // the WLAM's latent size (wlam::kLatentDim)
  int feature_dim = 0;
  int segment = 30;
  std::string model_config;
  std::vector<float> z_bar;  // transitions x latent_dim
  std::vector<float> g;      // transitions x feature_dim
  std::vector<float> c_seg;  // transitions x feature_dim
};

// Writes atomically. InvalidArgument when the arrays' sizes do not match the dims.
Status WriteAnnotation(const std::string& path, const EpisodeAnnotation& a);
// NotFound, or Corruption naming the file and what is wrong: not an annotation, checksum
// (truncated or damaged), version, a header that is not a JSON object or whose fields
// are missing, of the wrong type or out of bounds, or sizes that do not match it.
Expected<EpisodeAnnotation> ReadAnnotation(const std::string& path);

}  // namespace wla3::data
