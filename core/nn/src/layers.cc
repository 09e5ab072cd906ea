#include "wla3/nn/layers.h"

#include <cmath>

#include "wla3/common/check.h"

namespace wla3::nn {

Tensor Activate(const Tensor& x, Activation act) {
  switch (act) {
    case Activation::kGelu:
      return tensor::Gelu(x);
    case Activation::kRelu:
      return tensor::Relu(x);
    case Activation::kSilu:
      return tensor::Silu(x);
    case Activation::kTanh:
      return tensor::Tanh(x);
    case Activation::kNone:
      return x;
  }
  return x;
}

Linear::Linear(ParameterArena& arena, const std::string& prefix, int64_t in, int64_t out, bool bias)
    : arena_(&arena), in_(in), out_(out) {
  WLA3_CHECK(in > 0 && out > 0) << prefix << ": Linear " << in << " -> " << out;
  const float bound = 1.0f / std::sqrt(float(in));
  weight_ = arena.Add(prefix + ".weight", {out, in}, Init::Uniform(-bound, bound));
  if (bias) bias_ = arena.Add(prefix + ".bias", {out}, Init::Uniform(-bound, bound), false);
}

Tensor Linear::Forward(const Tensor& x) const { return tensor::Linear(x, weight(), bias()); }

Tensor Linear::ForwardGelu(const Tensor& x) const {
  return tensor::LinearGelu(x, weight(), bias());
}

LayerNorm::LayerNorm(ParameterArena& arena, const std::string& prefix, int64_t dim, float eps,
                     bool affine)
    : arena_(&arena), dim_(dim), eps_(eps) {
  if (affine) {
    gamma_ = arena.Add(prefix + ".weight", {dim}, Init::Ones(), false);
    beta_ = arena.Add(prefix + ".bias", {dim}, Init::Zeros(), false);
  }
}

Tensor LayerNorm::Forward(const Tensor& x) const {
  Tensor g = gamma_ >= 0 ? arena_->View(gamma_) : Tensor();
  Tensor b = beta_ >= 0 ? arena_->View(beta_) : Tensor();
  return tensor::LayerNorm(x, g, b, eps_);
}

Mlp::Mlp(ParameterArena& arena, const std::string& prefix, const MlpOptions& options)
    : fc1_(arena, prefix + ".fc1", options.in, options.hidden),
      fc2_(arena, prefix + ".fc2", options.hidden, options.out > 0 ? options.out : options.in),
      activation_(options.activation) {}

Tensor Mlp::Forward(const Tensor& x) const {
  if (activation_ == Activation::kGelu) return fc2_.Forward(fc1_.ForwardGelu(x));
  return fc2_.Forward(Activate(fc1_.Forward(x), activation_));
}

}  // namespace wla3::nn
