// Basic layers over a ParameterArena: Linear, LayerNorm, Mlp.
//
// Every layer registers its parameters under a name prefix in its constructor and
// holds only ParamIds, so layers are cheap to copy and never own memory. Forward()
// records on the current tape (tensor.h) like any op. Inputs are [..., features].
//
//   ParameterArena arena(seed);
//   Mlp mlp(arena, "head", {.in = 64, .hidden = 256, .out = 32});
//   Tensor y = mlp.Forward(x);          // x: [B, S, 64] -> [B, S, 32]
#pragma once

#include <string>

#include "wla3/nn/parameter_arena.h"
#include "wla3/tensor/ops.h"

namespace wla3::nn {

enum class Activation { kGelu, kRelu, kSilu, kTanh, kNone };
Tensor Activate(const Tensor& x, Activation act);

// y = x W^T + b; W: [out, in] (PyTorch layout), b: [out]. Parameters "<prefix>.weight",
// "<prefix>.bias". Init as torch.nn.Linear: U(-1/sqrt(in), 1/sqrt(in)) for both.
class Linear {
 public:
  Linear() = default;
  Linear(ParameterArena& arena, const std::string& prefix, int64_t in, int64_t out,
         bool bias = true);
  Tensor Forward(const Tensor& x) const;
  // Forward followed by GELU, fused (one pass for bias and activation).
  Tensor ForwardGelu(const Tensor& x) const;
  Tensor weight() const { return arena_->View(weight_); }
  Tensor bias() const { return bias_ >= 0 ? arena_->View(bias_) : Tensor(); }
  int64_t in() const { return in_; }
  int64_t out() const { return out_; }

 private:
  const ParameterArena* arena_ = nullptr;
  ParamId weight_ = -1, bias_ = -1;
  int64_t in_ = 0, out_ = 0;
};

// Over the last dim; parameters "<prefix>.weight" (ones), "<prefix>.bias" (zeros) unless
// affine is false.
class LayerNorm {
 public:
  LayerNorm() = default;
  LayerNorm(ParameterArena& arena, const std::string& prefix, int64_t dim, float eps = 1e-5f,
            bool affine = true);
  Tensor Forward(const Tensor& x) const;
  int64_t dim() const { return dim_; }

 private:
  const ParameterArena* arena_ = nullptr;
  ParamId gamma_ = -1, beta_ = -1;
  int64_t dim_ = 0;
  float eps_ = 1e-5f;
};

struct MlpOptions {
  int64_t in = 0;
  int64_t hidden = 0;
  int64_t out = 0;  // 0: same as in
  Activation activation = Activation::kGelu;
};

// Linear -> activation -> Linear. Parameters "<prefix>.fc1.*", "<prefix>.fc2.*".
class Mlp {
 public:
  Mlp() = default;
  Mlp(ParameterArena& arena, const std::string& prefix, const MlpOptions& options);
  Tensor Forward(const Tensor& x) const;

 private:
  Linear fc1_, fc2_;
  Activation activation_ = Activation::kGelu;
};

}  // namespace wla3::nn
