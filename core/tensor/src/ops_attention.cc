// Multi-head scaled dot-product attention, one task per (batch entry, head): two GEMMs
// and a row softmax on strided views of the packed projections, so heads are never
// copied out. Probabilities are kept for the backward rule only when recording.
#include <Eigen/Core>
#include <cmath>
#include <limits>
#include <vector>

#include "gemm.h"
#include "tensor_impl.h"
#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {

using internal::Gemm;
using internal::ImplPtr;
using Arr = Eigen::Map<Eigen::ArrayXf>;
using CArr = Eigen::Map<const Eigen::ArrayXf>;

// One of q, k, v: columns [offset, offset + D) of a [B, S, ld] tensor.
struct Operand {
  ImplPtr impl;
  int64_t ld;
  int64_t offset;
};

struct Geometry {
  int64_t batch, sq, sk, heads, dh, d;
};

// The keep-mask broadcast to [B, Sq, Sk]: element (b, i, j) at b*sb + i*si + j.
struct MaskView {
  const float* data = nullptr;
  int64_t sb = 0, si = 0;
  bool causal = false;
};

MaskView MakeMaskView(const AttentionMask& mask, const Geometry& g) {
  MaskView m;
  m.causal = mask.causal;
  if (!mask.keep.defined()) return m;
  const Shape& s = mask.keep.shape();
  WLA3_CHECK(s.rank() == 2 || s.rank() == 3) << "attention mask " << s.ToString();
  const int64_t mb = s.rank() == 3 ? s.dim(0) : 1;
  const int64_t mi = s.dim(-2), mj = s.dim(-1);
  WLA3_CHECK((mb == g.batch || mb == 1) && (mi == g.sq || mi == 1) && mj == g.sk)
      << "attention mask " << s.ToString() << " does not fit [" << g.batch << ", " << g.sq << ", "
      << g.sk << "]";
  m.data = mask.keep.data();
  m.si = mi == 1 ? 0 : mj;
  m.sb = mb == 1 ? 0 : mi * mj;
  return m;
}

// Scratch reused by a thread across calls (no allocation per head once warm).
float* Scratch(size_t n) {
  thread_local std::vector<float> buf;
  if (buf.size() < n) buf.resize(n);
  return buf.data();
}

// p (sq x sk) holds scaled scores on entry, probabilities on exit.
void MaskedSoftmaxRows(float* p, const Geometry& g, const MaskView& m, int64_t b) {
  constexpr float kNegInf = -std::numeric_limits<float>::infinity();
  for (int64_t i = 0; i < g.sq; ++i) {
    Arr row(p + i * g.sk, g.sk);
    if (m.data != nullptr) {
      const float* keep = m.data + b * m.sb + i * m.si;
      for (int64_t j = 0; j < g.sk; ++j) {
        if (keep[j] == 0.0f) row[j] = kNegInf;
      }
    }
    if (m.causal) {
      for (int64_t j = i + 1; j < g.sk; ++j) row[j] = kNegInf;
    }
    const float mx = row.maxCoeff();
    if (mx == kNegInf) {  // every key blocked: this query attends to nothing
      row.setZero();
      continue;
    }
    row = (row - mx).exp();
    row /= row.sum();
  }
}

Tensor AttentionImpl(const Operand& q, const Operand& k, const Operand& v, const Geometry& g,
                     const AttentionMask& mask, bool record) {
  const MaskView mv = MakeMaskView(mask, g);
  const float scale = 1.0f / std::sqrt(float(g.dh));
  Tensor out = internal::NewTensor(Shape{g.batch, g.sq, g.d});
  Tensor probs;
  if (record) probs = internal::NewTensor(Shape{g.batch, g.heads, g.sq, g.sk});
  float* po = out.data();
  float* pp = record ? probs.data() : nullptr;
  const int64_t tasks = g.batch * g.heads, block = g.sq * g.sk;
  internal::ParallelFor(tasks, 1, [&](int64_t s, int64_t e) {
    for (int64_t t = s; t < e; ++t) {
      const int64_t b = t / g.heads, h = t % g.heads;
      float* p = record ? pp + t * block : Scratch(size_t(block));
      const float* qb = q.impl->data + b * g.sq * q.ld + q.offset + h * g.dh;
      const float* kb = k.impl->data + b * g.sk * k.ld + k.offset + h * g.dh;
      const float* vb = v.impl->data + b * g.sk * v.ld + v.offset + h * g.dh;
      Gemm(qb, g.sq, g.dh, q.ld, false, kb, g.sk, g.dh, k.ld, true, p, g.sk, false);
      Arr(p, block) *= scale;
      MaskedSoftmaxRows(p, g, mv, b);
      Gemm(p, g.sq, g.sk, g.sk, false, vb, g.sk, g.dh, v.ld, false, po + b * g.sq * g.d + h * g.dh,
           g.d, false);
    }
  });
  if (record) {
    ImplPtr oi = out.impl(), pi = probs.impl();
    internal::Record(out, {q.impl.get(), k.impl.get(), v.impl.get()},
                     [q, k, v, g, oi, pi, scale, tasks, block]() {
                       float* gq = internal::GradOf(q.impl);
                       float* gk = internal::GradOf(k.impl);
                       float* gv = internal::GradOf(v.impl);
                       const float* go = oi->grad;
                       internal::ParallelFor(tasks, 1, [&](int64_t s, int64_t e) {
                         float* dp = Scratch(size_t(block));
                         for (int64_t t = s; t < e; ++t) {
                           const int64_t b = t / g.heads, h = t % g.heads;
                           const float* p = pi->data + t * block;
                           const int64_t qo = b * g.sq * q.ld + q.offset + h * g.dh;
                           const int64_t ko = b * g.sk * k.ld + k.offset + h * g.dh;
                           const int64_t vo = b * g.sk * v.ld + v.offset + h * g.dh;
                           const float* dob = go + b * g.sq * g.d + h * g.dh;
                           // dP = dO V^T; dV += P^T dO.
                           Gemm(dob, g.sq, g.dh, g.d, false, v.impl->data + vo, g.sk, g.dh, v.ld,
                                true, dp, g.sk, false);
                           if (gv)
                             Gemm(p, g.sq, g.sk, g.sk, true, dob, g.sq, g.dh, g.d, false, gv + vo,
                                  v.ld, true);
                           // dS = P * (dP - rowsum(dP * P)) * scale (blocked entries have P = 0).
                           for (int64_t i = 0; i < g.sq; ++i) {
                             CArr pr(p + i * g.sk, g.sk);
                             Arr dr(dp + i * g.sk, g.sk);
                             const float dot = (pr * dr).sum();
                             dr = pr * (dr - dot) * scale;
                           }
                           if (gq) {
                             Gemm(dp, g.sq, g.sk, g.sk, false, k.impl->data + ko, g.sk, g.dh, k.ld,
                                  false, gq + qo, q.ld, true);
                           }
                           if (gk) {
                             Gemm(dp, g.sq, g.sk, g.sk, true, q.impl->data + qo, g.sq, g.dh, q.ld,
                                  false, gk + ko, k.ld, true);
                           }
                         }
                       });
                     });
  }
  return out;
}

void CheckHeads(int64_t d, int num_heads) {
  WLA3_CHECK(num_heads > 0 && d % num_heads == 0)
      << "attention width " << d << " not divisible into " << num_heads << " heads";
}

}  // namespace

Tensor ScaledDotProductAttention(const Tensor& q, const Tensor& k, const Tensor& v, int num_heads,
                                 const AttentionMask& mask) {
  WLA3_CHECK(q.rank() == 3 && k.rank() == 3 && v.rank() == 3)
      << "attention wants [B, S, D] operands";
  WLA3_CHECK(k.shape() == v.shape()) << k.shape().ToString() << " vs " << v.shape().ToString();
  WLA3_CHECK(q.dim(0) == k.dim(0) && q.dim(2) == k.dim(2))
      << "attention q " << q.shape().ToString() << " vs k " << k.shape().ToString();
  const int64_t d = q.dim(2);
  CheckHeads(d, num_heads);
  const Geometry g{q.dim(0), q.dim(1), k.dim(1), num_heads, d / num_heads, d};
  const bool record = internal::ShouldRecord({&q, &k, &v});
  return AttentionImpl({q.impl(), d, 0}, {k.impl(), d, 0}, {v.impl(), d, 0}, g, mask, record);
}

Tensor SelfAttentionPacked(const Tensor& qkv, int num_heads, const AttentionMask& mask) {
  WLA3_CHECK(qkv.rank() == 3 && qkv.dim(2) % 3 == 0)
      << "packed qkv wants [B, S, 3D], got " << qkv.shape().ToString();
  const int64_t d = qkv.dim(2) / 3, ld = qkv.dim(2);
  CheckHeads(d, num_heads);
  const Geometry g{qkv.dim(0), qkv.dim(1), qkv.dim(1), num_heads, d / num_heads, d};
  const bool record = internal::ShouldRecord({&qkv});
  return AttentionImpl({qkv.impl(), ld, 0}, {qkv.impl(), ld, d}, {qkv.impl(), ld, 2 * d}, g, mask,
                       record);
}

Tensor CrossAttentionPacked(const Tensor& q, const Tensor& kv, int num_heads,
                            const AttentionMask& mask) {
  WLA3_CHECK(q.rank() == 3 && kv.rank() == 3 && kv.dim(2) == 2 * q.dim(2) && kv.dim(0) == q.dim(0))
      << "cross attention q " << q.shape().ToString() << " vs packed kv " << kv.shape().ToString();
  const int64_t d = q.dim(2);
  CheckHeads(d, num_heads);
  const Geometry g{q.dim(0), q.dim(1), kv.dim(1), num_heads, d / num_heads, d};
  const bool record = internal::ShouldRecord({&q, &kv});
  return AttentionImpl({q.impl(), d, 0}, {kv.impl(), 2 * d, 0}, {kv.impl(), 2 * d, d}, g, mask,
                       record);
}

}  // namespace wla3::tensor
