// Embeddings and conditioning: PatchEmbed (images -> patch tokens), the sinusoidal time
// embedding, FiLM, and adaptive layer norm (LN whose scale and shift come from a
// condition, as in DiT / flow-matching experts).
#pragma once

#include <string>

#include "wla3/nn/layers.h"

namespace wla3::nn {

struct PatchEmbedOptions {
  int64_t channels = 3;
  int64_t height = 0, width = 0;  // REQUIRES: divisible by patch
  int64_t patch = 8;
  int64_t dim = 0;
  bool position_embedding = true;  // learned "<prefix>.pos" [num_patches, dim]
};

// images [B, C, H, W] -> tokens [B, (H/p)(W/p), dim]; equal to a Conv2d with
// kernel = stride = p (weight "<prefix>.proj.weight" is [dim, C*p*p], i.e. the conv
// weight flattened) plus the optional position embedding.
class PatchEmbed {
 public:
  PatchEmbed() = default;
  PatchEmbed(ParameterArena& arena, const std::string& prefix, const PatchEmbedOptions& options);
  Tensor Forward(const Tensor& images) const;
  int64_t num_patches() const { return num_patches_; }

 private:
  const ParameterArena* arena_ = nullptr;
  Linear proj_;
  ParamId pos_ = -1;
  int64_t patch_ = 8, num_patches_ = 0;
};

// t: [B] (e.g. flow-matching time in [0, 1], scaled by `scale`) -> [B, dim]:
// [cos(t*scale*f_i), sin(t*scale*f_i)], f_i = max_period^(-i/(dim/2)). Not
// differentiated with respect to t. REQUIRES: dim even.
Tensor SinusoidalTimeEmbedding(const Tensor& t, int64_t dim, float scale = 1000.0f,
                               float max_period = 10000.0f);

// x * (1 + scale) + shift with (scale, shift) = Linear(cond) split in halves.
// Parameters "<prefix>.proj" [2*dim, cond_dim], zero-initialised so that the
// modulation starts as the identity. x: [B, S, dim] or [B, dim]; cond: [B, cond_dim].
class Film {
 public:
  Film() = default;
  Film(ParameterArena& arena, const std::string& prefix, int64_t dim, int64_t cond_dim);
  Tensor Forward(const Tensor& x, const Tensor& cond) const;

 private:
  Linear proj_;
  int64_t dim_ = 0;
};

// LayerNorm without affine parameters followed by Film: the adaptive norm of a
// time-conditioned block.
class AdaLayerNorm {
 public:
  AdaLayerNorm() = default;
  AdaLayerNorm(ParameterArena& arena, const std::string& prefix, int64_t dim, int64_t cond_dim,
               float eps = 1e-5f);
  Tensor Forward(const Tensor& x, const Tensor& cond) const;

 private:
  LayerNorm norm_;
  Film film_;
};

}  // namespace wla3::nn
