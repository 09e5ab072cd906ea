#include "wla3/nn/embedding.h"

#include <cmath>

#include "wla3/common/check.h"

namespace wla3::nn {

PatchEmbed::PatchEmbed(ParameterArena& arena, const std::string& prefix,
                       const PatchEmbedOptions& options)
    : arena_(&arena), patch_(options.patch) {
  WLA3_CHECK(options.patch > 0 && options.height % options.patch == 0 &&
             options.width % options.patch == 0)
      << prefix << ": patch " << options.patch << " does not divide " << options.height << "x"
      << options.width;
  num_patches_ = (options.height / options.patch) * (options.width / options.patch);
  proj_ = Linear(arena, prefix + ".proj", options.channels * options.patch * options.patch,
                 options.dim);
  if (options.position_embedding) {
    pos_ = arena.Add(prefix + ".pos", {num_patches_, options.dim}, Init::Normal(0, 0.02f));
  }
}

Tensor PatchEmbed::Forward(const Tensor& images) const {
  Tensor tokens = proj_.Forward(tensor::Patchify(images, int(patch_)));
  WLA3_CHECK_EQ(tokens.dim(1), num_patches_) << "image size differs from PatchEmbedOptions";
  if (pos_ >= 0) tokens = tensor::Add(tokens, arena_->View(pos_));
  return tokens;
}

Tensor SinusoidalTimeEmbedding(const Tensor& t, int64_t dim, float scale, float max_period) {
  WLA3_CHECK(t.rank() == 1 && dim > 0 && dim % 2 == 0)
      << "time embedding of " << t.shape().ToString() << " to " << dim;
  const int64_t b = t.dim(0), half = dim / 2;
  std::vector<float> v(size_t(b * dim));
  for (int64_t i = 0; i < b; ++i) {
    for (int64_t j = 0; j < half; ++j) {
      const double freq = std::exp(-std::log(double(max_period)) * double(j) / double(half));
      const double arg = double(t.data()[i]) * scale * freq;
      v[size_t(i * dim + j)] = float(std::cos(arg));
      v[size_t(i * dim + half + j)] = float(std::sin(arg));
    }
  }
  return Tensor::FromVector({b, dim}, v);
}

Film::Film(ParameterArena& arena, const std::string& prefix, int64_t dim, int64_t cond_dim)
    : dim_(dim) {
  // Zero weights and bias: scale = shift = 0, the identity modulation at init.
  proj_ = Linear(arena, prefix + ".proj", cond_dim, 2 * dim);
  float* w = arena.data() + arena.info(arena.Find(prefix + ".proj.weight")).offset;
  float* bias = arena.data() + arena.info(arena.Find(prefix + ".proj.bias")).offset;
  std::fill(w, w + 2 * dim * cond_dim, 0.0f);
  std::fill(bias, bias + 2 * dim, 0.0f);
}

Tensor Film::Forward(const Tensor& x, const Tensor& cond) const {
  WLA3_CHECK(cond.rank() == 2 && cond.dim(0) == x.dim(0) && x.dim(-1) == dim_)
      << "Film: x " << x.shape().ToString() << ", cond " << cond.shape().ToString();
  Tensor ss = proj_.Forward(cond);  // [B, 2D]
  if (x.rank() == 3) ss = tensor::Reshape(ss, {ss.dim(0), 1, 2 * dim_});
  Tensor scale = tensor::Slice(ss, -1, 0, dim_);
  Tensor shift = tensor::Slice(ss, -1, dim_, dim_);
  return tensor::Add(tensor::Mul(x, tensor::AddScalar(scale, 1.0f)), shift);
}

AdaLayerNorm::AdaLayerNorm(ParameterArena& arena, const std::string& prefix, int64_t dim,
                           int64_t cond_dim, float eps)
    : norm_(arena, prefix + ".norm", dim, eps, /*affine=*/false),
      film_(arena, prefix + ".film", dim, cond_dim) {}

Tensor AdaLayerNorm::Forward(const Tensor& x, const Tensor& cond) const {
  return film_.Forward(norm_.Forward(x), cond);
}

}  // namespace wla3::nn
