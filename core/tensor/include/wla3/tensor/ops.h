// Differentiable ops on Tensors. Each op computes its output eagerly and, when it is
// recorded (tensor.h: a Tape is active, no NoGradGuard, an input requires a gradient),
// pushes its backward rule onto the tape. Axes may be negative (counted from the end).
//
// Broadcasting follows NumPy: shapes are aligned at the last dim, and a dim of 1 (or a
// missing leading dim) stretches to match. Gradients of broadcast inputs are summed
// over the stretched dims.
//
// Preconditions (matching shapes, valid axes) are invariants of the calling model code
// and are checked with WLA3_CHECK; none of these ops reads user files or network input.
#pragma once

#include <cstdint>
#include <vector>

#include "wla3/tensor/rng.h"
#include "wla3/tensor/tensor.h"

namespace wla3::tensor {

// ---- Element-wise binary ops with broadcasting ------------------------------------
Tensor Add(const Tensor& a, const Tensor& b);
Tensor Sub(const Tensor& a, const Tensor& b);
Tensor Mul(const Tensor& a, const Tensor& b);
Tensor Div(const Tensor& a, const Tensor& b);
// The shape Add(a, b) would have. CHECK-fails when a and b do not broadcast.
Shape BroadcastShape(const Shape& a, const Shape& b);

// ---- Scalar ops -------------------------------------------------------------------
Tensor Scale(const Tensor& x, float factor);     // x * factor
Tensor AddScalar(const Tensor& x, float value);  // x + value
Tensor Neg(const Tensor& x);

// ---- Unary math and activations ---------------------------------------------------
Tensor Exp(const Tensor& x);
Tensor Log(const Tensor& x);   // natural log; x > 0
Tensor Sqrt(const Tensor& x);  // x >= 0; the gradient at 0 is +inf, as in PyTorch
Tensor Square(const Tensor& x);
Tensor Relu(const Tensor& x);  // gradient 0 at x == 0
Tensor Gelu(const Tensor& x);  // exact form 0.5 x (1 + erf(x / sqrt 2)), as torch's default
Tensor Silu(const Tensor& x);  // x * sigmoid(x)
Tensor Tanh(const Tensor& x);
Tensor Sigmoid(const Tensor& x);

// ---- Matrix products --------------------------------------------------------------
// a: [..., M, K] (or [..., K, M] when transpose_a), b: [..., K, N] (or [..., N, K]).
// Batch dims of a and b must be equal, or b must be rank 2 (one matrix shared by every
// batch entry of a). Output: [..., M, N].
Tensor MatMul(const Tensor& a, const Tensor& b, bool transpose_a = false, bool transpose_b = false);
// x: [..., in], weight: [out, in] (PyTorch's nn.Linear layout), bias: [out] or
// undefined. Output: [..., out] = x weight^T + bias, as one GEMM over all leading dims.
Tensor Linear(const Tensor& x, const Tensor& weight, const Tensor& bias);
// Gelu(Linear(x, weight, bias)) with the bias and activation fused into one pass.
Tensor LinearGelu(const Tensor& x, const Tensor& weight, const Tensor& bias);

// ---- Shape ops --------------------------------------------------------------------
// REQUIRES: shape.numel() == x.numel(). Shares the data (no copy).
Tensor Reshape(const Tensor& x, const Shape& shape);
// Output dim i is input dim perm[i]. REQUIRES: perm is a permutation of 0..rank-1.
Tensor Permute(const Tensor& x, const std::vector<int>& perm);
Tensor Transpose(const Tensor& x, int axis0, int axis1);
// REQUIRES: equal ranks, equal dims except along `axis`.
Tensor Concat(const std::vector<Tensor>& xs, int axis);
// Elements [start, start + length) along `axis`.
Tensor Slice(const Tensor& x, int axis, int64_t start, int64_t length);
// Rows of x along `axis` at `indices` (repeats allowed; their gradients add up).
// REQUIRES: 0 <= indices[i] < x.dim(axis).
Tensor IndexSelect(const Tensor& x, int axis, const std::vector<int64_t>& indices);
// Images [B, C, H, W] to patch vectors [B, (H/p)*(W/p), C*p*p], patches in row-major
// order and each vector ordered (c, dy, dx) like a Conv2d weight [D, C, p, p].
// REQUIRES: H and W divisible by p.
Tensor Patchify(const Tensor& images, int patch);
// Sliding windows of a channels-last image batch, the input of a convolution as one
// GEMM: x [B, H, W, C] -> [B, Ho*Wo, k*k*C], windows in row-major order and each vector
// ordered (dy, dx, c); Ho = (H + 2 pad - k) / stride + 1 (likewise Wo). Positions in the
// zero padding read 0. Linear(Im2Col(x, k, s, p), weight [D, k*k*C], bias) is a Conv2d
// whose output [B, Ho*Wo, D] is again channels-last.
// REQUIRES: kernel, stride >= 1; 0 <= pad < kernel; H + 2 pad >= kernel (and W).
Tensor Im2Col(const Tensor& x, int kernel, int stride, int pad);

// ---- Reductions -------------------------------------------------------------------
// Sum or mean over `axes` (each listed once). keepdim keeps reduced dims as size 1.
Tensor Sum(const Tensor& x, const std::vector<int>& axes, bool keepdim = false);
Tensor Mean(const Tensor& x, const std::vector<int>& axes, bool keepdim = false);
Tensor SumAll(const Tensor& x);   // rank-0 result, accumulated in double
Tensor MeanAll(const Tensor& x);  // rank-0 result, accumulated in double

// ---- Normalisation ----------------------------------------------------------------
Tensor Softmax(const Tensor& x);     // over the last axis
Tensor LogSoftmax(const Tensor& x);  // over the last axis
// Over the last axis: (x - mean) / sqrt(var + eps) * gamma + beta, biased variance.
// gamma, beta: [D] or undefined (no affine part).
Tensor LayerNorm(const Tensor& x, const Tensor& gamma, const Tensor& beta, float eps = 1e-5f);

// ---- Attention --------------------------------------------------------------------
// Multi-head scaled dot-product attention with the heads packed along the last dim:
// head h of a [B, S, H*dh] tensor is columns [h*dh, (h+1)*dh).
//   q: [B, Sq, D], k and v: [B, Sk, D]   ->   [B, Sq, D],  D = num_heads * dh,
//   out = softmax(q k^T / sqrt(dh) + mask) v  per batch entry and head.
// mask: undefined, or a keep-mask (1 attend, 0 blocked; not differentiated) of shape
// [Sq, Sk], [B, Sq, Sk], [B, 1, Sk] or [1, Sq, Sk]. causal additionally blocks keys
// after the query position. A query row with every key blocked yields zeros.
struct AttentionMask {
  Tensor keep;
  bool causal = false;
};
Tensor ScaledDotProductAttention(const Tensor& q, const Tensor& k, const Tensor& v, int num_heads,
                                 const AttentionMask& mask = {});
// Self-attention on a packed projection qkv: [B, S, 3D] = [q | k | v] along the last
// dim (one GEMM for all three projections, no split copies).
Tensor SelfAttentionPacked(const Tensor& qkv, int num_heads, const AttentionMask& mask = {});
// Cross-attention with packed keys and values kv: [B, Sk, 2D] = [k | v].
Tensor CrossAttentionPacked(const Tensor& q, const Tensor& kv, int num_heads,
                            const AttentionMask& mask = {});

// ---- Random masks and noise (explicit seeds; see DESIGN.md §5) ---------------------
// Inverted-dropout mask: each element is 0 with probability p, else 1 / (1 - p). The
// element at flat index i depends only on (seed, i). REQUIRES: 0 <= p < 1.
Tensor DropoutMask(const Shape& shape, float p, uint64_t seed);
// x * DropoutMask(x.shape(), p, seed); x itself when p == 0.
Tensor Dropout(const Tensor& x, float p, uint64_t seed);
// Standard-normal noise, element i depending only on (seed, i).
Tensor NormalNoise(const Shape& shape, uint64_t seed);
Tensor RandomNormal(const Shape& shape, Rng& rng, float stddev = 1.0f);
Tensor RandomUniform(const Shape& shape, Rng& rng, float low, float high);

// ---- Losses and probabilistic helpers ---------------------------------------------
// mean((pred - target)^2) over every element. REQUIRES: equal shapes.
Tensor MseLoss(const Tensor& pred, const Tensor& target);
// sum(mask * (pred - target)^2): the numerator of a masked MSE. mask broadcasts to
// pred's shape and is not differentiated. Data-parallel training divides by the
// globally reduced count (DESIGN.md §5).
Tensor MaskedSquaredErrorSum(const Tensor& pred, const Tensor& target, const Tensor& mask);
// sum(mask * (pred - target)^2) / denominator; REQUIRES: denominator > 0.
Tensor MaskedMse(const Tensor& pred, const Tensor& target, const Tensor& mask, float denominator);
// MaskedMse with denominator = sum of the mask broadcast to pred's shape (0 when the
// mask is empty: the result is then 0 with a zero gradient).
Tensor MaskedMse(const Tensor& pred, const Tensor& target, const Tensor& mask);
// The mask broadcast to `shape`, summed: the local denominator of MaskedMse.
double MaskCount(const Tensor& mask, const Shape& shape);
// Cosine similarity along the last axis: a.b / sqrt(max(|a|^2 |b|^2, eps^2)), as
// torch.nn.functional.cosine_similarity. Output drops the last axis.
Tensor CosineSimilarity(const Tensor& a, const Tensor& b, float eps = 1e-8f);
// KL(N(mu, exp(logvar)) || N(0, I)) summed over the last axis:
// 0.5 * sum(exp(logvar) + mu^2 - 1 - logvar). Output drops the last axis.
Tensor GaussianKlToStandardNormal(const Tensor& mu, const Tensor& logvar);
// The reparameterisation trick: mu + exp(0.5 logvar) * noise (noise not differentiated).
Tensor Reparameterize(const Tensor& mu, const Tensor& logvar, const Tensor& noise);

}  // namespace wla3::tensor
