#include "wla3/nn/attention.h"

#include "wla3/common/check.h"

namespace wla3::nn {

MultiHeadAttention::MultiHeadAttention(ParameterArena& arena, const std::string& prefix,
                                       const MultiHeadAttentionOptions& options, bool cross)
    : num_heads_(options.num_heads), cross_(cross) {
  const int64_t d = options.dim;
  WLA3_CHECK(d > 0 && options.num_heads > 0 && d % options.num_heads == 0)
      << prefix << ": width " << d << " not divisible into " << options.num_heads << " heads";
  const int64_t dc = options.context_dim > 0 ? options.context_dim : d;
  if (cross) {
    q_ = Linear(arena, prefix + ".q", d, d, options.bias);
    kv_ = Linear(arena, prefix + ".kv", dc, 2 * d, options.bias);
  } else {
    qkv_ = Linear(arena, prefix + ".qkv", d, 3 * d, options.bias);
  }
  out_ = Linear(arena, prefix + ".out", d, d, options.bias);
}

Tensor MultiHeadAttention::Forward(const Tensor& x, const AttentionMask& mask) const {
  WLA3_CHECK(!cross_) << "cross-attention layer called without a context";
  return out_.Forward(tensor::SelfAttentionPacked(qkv_.Forward(x), num_heads_, mask));
}

Tensor MultiHeadAttention::Forward(const Tensor& x, const Tensor& context,
                                   const AttentionMask& mask) const {
  WLA3_CHECK(cross_) << "self-attention layer called with a context";
  return out_.Forward(
      tensor::CrossAttentionPacked(q_.Forward(x), kv_.Forward(context), num_heads_, mask));
}

TransformerBlock::TransformerBlock(ParameterArena& arena, const std::string& prefix,
                                   const TransformerBlockOptions& options)
    : ln1_(arena, prefix + ".ln1", options.dim, options.eps),
      ln2_(arena, prefix + ".ln2", options.dim, options.eps),
      attn_(arena, prefix + ".attn", {options.dim, options.num_heads, 0, true}),
      fc1_(arena, prefix + ".mlp.fc1", options.dim, options.dim * options.mlp_ratio),
      fc2_(arena, prefix + ".mlp.fc2", options.dim * options.mlp_ratio, options.dim),
      activation_(options.activation) {}

Tensor TransformerBlock::Forward(const Tensor& x, const AttentionMask& mask) const {
  Tensor h = tensor::Add(x, attn_.Forward(ln1_.Forward(x), mask));
  Tensor n = ln2_.Forward(h);
  Tensor m = activation_ == Activation::kGelu ? fc1_.ForwardGelu(n)
                                              : Activate(fc1_.Forward(n), activation_);
  return tensor::Add(h, fc2_.Forward(m));
}

PerceiverBlock::PerceiverBlock(ParameterArena& arena, const std::string& prefix,
                               const PerceiverBlockOptions& options)
    : arena_(&arena), num_latents_(options.num_latents), dim_(options.dim) {
  const int64_t d = options.dim;
  const int64_t dc = options.context_dim > 0 ? options.context_dim : d;
  if (options.num_latents > 0) {
    latents_ = arena.Add(prefix + ".latents", {options.num_latents, d}, Init::Normal(0, 0.02f));
  }
  ln_q_ = LayerNorm(arena, prefix + ".ln_q", d, options.eps);
  ln_kv_ = LayerNorm(arena, prefix + ".ln_kv", dc, options.eps);
  cross_ = MultiHeadAttention(arena, prefix + ".cross", {d, options.num_heads, dc, true}, true);
  ln_mlp_ = LayerNorm(arena, prefix + ".ln_mlp", d, options.eps);
  mlp_ = Mlp(arena, prefix + ".mlp", {d, d * options.mlp_ratio, d, Activation::kGelu});
  for (int i = 0; i < options.num_self_layers; ++i) {
    self_.emplace_back(arena, prefix + ".self." + std::to_string(i),
                       TransformerBlockOptions{d, options.num_heads, options.mlp_ratio,
                                               Activation::kGelu, options.eps});
  }
}

Tensor PerceiverBlock::Forward(const Tensor& latents, const Tensor& context,
                               const AttentionMask& context_mask) const {
  Tensor h = tensor::Add(
      latents, cross_.Forward(ln_q_.Forward(latents), ln_kv_.Forward(context), context_mask));
  h = tensor::Add(h, mlp_.Forward(ln_mlp_.Forward(h)));
  for (const TransformerBlock& block : self_) h = block.Forward(h);
  return h;
}

Tensor PerceiverBlock::InitialLatents(int64_t batch) const {
  WLA3_CHECK(latents_ >= 0) << "PerceiverBlock built without learned latents";
  // Broadcasting a zero batch against the [L, D] latents keeps the gradient path.
  return tensor::Add(Tensor::Zeros({batch, num_latents_, dim_}), arena_->View(latents_));
}

}  // namespace wla3::nn
