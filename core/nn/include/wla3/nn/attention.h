// Attention layers: MultiHeadAttention, the pre-norm TransformerBlock, and the
// PerceiverBlock (latent queries cross-attending to a context).
//
// Shapes: tokens are [B, S, D]; masks follow tensor::AttentionMask (1 = attend).
//
//   TransformerBlock block(arena, "blocks.0", {.dim = 128, .num_heads = 4});
//   x = block.Forward(x);                                  // [B, S, 128]
//   PerceiverBlock p(arena, "lara.0", {.dim = 256, .context_dim = 512, .num_heads = 8});
//   latents = p.Forward(latents, context, {context_keep_mask});
#pragma once

#include <string>
#include <vector>

#include "wla3/nn/layers.h"

namespace wla3::nn {

using tensor::AttentionMask;

struct MultiHeadAttentionOptions {
  int64_t dim = 0;  // query (and output) width, divisible by num_heads
  int num_heads = 1;
  int64_t context_dim = 0;  // key/value source width for cross-attention; 0: dim
  bool bias = true;
};

// Self-attention uses one packed projection "<prefix>.qkv" [3D, D] (as PyTorch's
// in_proj_weight: rows q, k, v); cross-attention uses "<prefix>.q" [D, D] and a packed
// "<prefix>.kv" [2D, context_dim]. Output projection "<prefix>.out". Construct with
// cross = true for the cross-attention parameter set.
class MultiHeadAttention {
 public:
  MultiHeadAttention() = default;
  MultiHeadAttention(ParameterArena& arena, const std::string& prefix,
                     const MultiHeadAttentionOptions& options, bool cross = false);
  // REQUIRES: constructed with cross = false. x: [B, S, D].
  Tensor Forward(const Tensor& x, const AttentionMask& mask = {}) const;
  // REQUIRES: constructed with cross = true. x: [B, Sq, D], context: [B, Sk, context_dim].
  Tensor Forward(const Tensor& x, const Tensor& context, const AttentionMask& mask = {}) const;

 private:
  Linear qkv_, q_, kv_, out_;
  int num_heads_ = 1;
  bool cross_ = false;
};

struct TransformerBlockOptions {
  int64_t dim = 0;
  int num_heads = 1;
  int64_t mlp_ratio = 4;
  Activation activation = Activation::kGelu;
  float eps = 1e-5f;
};

// Pre-norm: x + Attn(LN1(x)), then + MLP(LN2(x)). Parameters "<prefix>.ln1", ".attn",
// ".ln2", ".mlp" (torch's norm_first=True TransformerEncoderLayer, dropout 0).
class TransformerBlock {
 public:
  TransformerBlock() = default;
  TransformerBlock(ParameterArena& arena, const std::string& prefix,
                   const TransformerBlockOptions& options);
  Tensor Forward(const Tensor& x, const AttentionMask& mask = {}) const;

 private:
  LayerNorm ln1_, ln2_;
  MultiHeadAttention attn_;
  Linear fc1_, fc2_;
  Activation activation_ = Activation::kGelu;
};

struct PerceiverBlockOptions {
  int64_t dim = 0;          // latent width
  int64_t context_dim = 0;  // 0: dim
  int num_heads = 1;
  int64_t mlp_ratio = 4;
  int num_self_layers = 1;  // latent self-attention blocks after the cross-attention
  int64_t num_latents = 0;  // > 0: the block owns learned latents "<prefix>.latents"
  float eps = 1e-5f;
};

// latents + CrossAttn(LN_q(latents), LN_kv(context)), + MLP(LN(latents)), then
// num_self_layers TransformerBlocks over the latents. Parameters "<prefix>.ln_q",
// ".ln_kv", ".cross", ".ln_mlp", ".mlp", ".self.<i>".
class PerceiverBlock {
 public:
  PerceiverBlock() = default;
  PerceiverBlock(ParameterArena& arena, const std::string& prefix,
                 const PerceiverBlockOptions& options);
  // latents: [B, L, dim]; context: [B, S, context_dim]; context_mask blocks context
  // tokens ([B, 1, S] keep-mask for padding).
  Tensor Forward(const Tensor& latents, const Tensor& context,
                 const AttentionMask& context_mask = {}) const;
  // The learned latents broadcast to [batch, num_latents, dim]. REQUIRES: num_latents > 0.
  Tensor InitialLatents(int64_t batch) const;

 private:
  const ParameterArena* arena_ = nullptr;
  ParamId latents_ = -1;
  int64_t num_latents_ = 0, dim_ = 0;
  LayerNorm ln_q_, ln_kv_, ln_mlp_;
  MultiHeadAttention cross_;
  Mlp mlp_;
  std::vector<TransformerBlock> self_;
};

}  // namespace wla3::nn
