// Broadcasting element-wise binary ops and scalar ops.
#include <cstring>

#include "tensor_impl.h"
#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {

using internal::ImplPtr;

enum class BinaryOp { kAdd, kSub, kMul, kDiv };

template <BinaryOp op>
inline float Apply(float a, float b) {
  if constexpr (op == BinaryOp::kAdd) return a + b;
  if constexpr (op == BinaryOp::kSub) return a - b;
  if constexpr (op == BinaryOp::kMul) return a * b;
  if constexpr (op == BinaryOp::kDiv) return a / b;
}
// d(a op b)/da and d(a op b)/db.
template <BinaryOp op>
inline float DerivA(float a, float b) {
  if constexpr (op == BinaryOp::kAdd || op == BinaryOp::kSub) return 1.0f;
  if constexpr (op == BinaryOp::kMul) return b;
  if constexpr (op == BinaryOp::kDiv) return 1.0f / b;
}
template <BinaryOp op>
inline float DerivB(float a, float b) {
  if constexpr (op == BinaryOp::kAdd) return 1.0f;
  if constexpr (op == BinaryOp::kSub) return -1.0f;
  if constexpr (op == BinaryOp::kMul) return a;
  if constexpr (op == BinaryOp::kDiv) return -a / (b * b);
}

// Visits every output element in order with the offsets of both operands:
// fn(out_index, a_offset, b_offset).
template <typename Fn>
void ForEachBroadcast(const internal::Strided4& sa, const internal::Strided4& sb, Fn&& fn) {
  const auto& d = sa.dims;
  int64_t o = 0;
  for (int64_t i0 = 0; i0 < d[0]; ++i0) {
    for (int64_t i1 = 0; i1 < d[1]; ++i1) {
      for (int64_t i2 = 0; i2 < d[2]; ++i2) {
        int64_t ao = i0 * sa.strides[0] + i1 * sa.strides[1] + i2 * sa.strides[2];
        int64_t bo = i0 * sb.strides[0] + i1 * sb.strides[1] + i2 * sb.strides[2];
        for (int64_t i3 = 0; i3 < d[3]; ++i3, ++o) {
          fn(o, ao + i3 * sa.strides[3], bo + i3 * sb.strides[3]);
        }
      }
    }
  }
}

template <BinaryOp op>
Tensor Binary(const Tensor& a, const Tensor& b) {
  const Shape out_shape = BroadcastShape(a.shape(), b.shape());
  Tensor out = internal::NewTensor(out_shape);
  const float* pa = a.data();
  const float* pb = b.data();
  float* po = out.data();
  const int64_t n = out.numel();
  const bool same = a.shape() == out_shape && b.shape() == out_shape;
  const auto sa = internal::BroadcastStrides(a.shape(), out_shape);
  const auto sb = internal::BroadcastStrides(b.shape(), out_shape);
  if (same) {
    internal::ParallelFor(n, internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
      for (int64_t i = s; i < e; ++i) po[i] = Apply<op>(pa[i], pb[i]);
    });
  } else {
    ForEachBroadcast(sa, sb,
                     [&](int64_t o, int64_t ao, int64_t bo) { po[o] = Apply<op>(pa[ao], pb[bo]); });
  }
  if (internal::ShouldRecord({&a, &b})) {
    ImplPtr ai = a.impl(), bi = b.impl(), oi = out.impl();
    internal::Record(out, {ai.get(), bi.get()}, [ai, bi, oi, sa, sb, same]() {
      const float* g = oi->grad;
      const float* xa = ai->data;
      const float* xb = bi->data;
      float* ga = internal::GradOf(ai);
      float* gb = internal::GradOf(bi);
      const int64_t n = oi->shape.numel();
      if (same) {
        internal::ParallelFor(n, internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
          if (ga != nullptr) {
            for (int64_t i = s; i < e; ++i) ga[i] += g[i] * DerivA<op>(xa[i], xb[i]);
          }
          if (gb != nullptr) {
            for (int64_t i = s; i < e; ++i) gb[i] += g[i] * DerivB<op>(xa[i], xb[i]);
          }
        });
        return;
      }
      // Broadcast operands receive sums over the stretched dims; a sequential pass
      // keeps those sums race-free.
      ForEachBroadcast(sa, sb, [&](int64_t o, int64_t ao, int64_t bo) {
        if (ga != nullptr) ga[ao] += g[o] * DerivA<op>(xa[ao], xb[bo]);
        if (gb != nullptr) gb[bo] += g[o] * DerivB<op>(xa[ao], xb[bo]);
      });
    });
  }
  return out;
}

// y = x * factor + offset.
Tensor Affine(const Tensor& x, float factor, float offset) {
  Tensor out = internal::NewTensor(x.shape());
  const float* px = x.data();
  float* po = out.data();
  internal::ParallelFor(x.numel(), internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
    for (int64_t i = s; i < e; ++i) po[i] = px[i] * factor + offset;
  });
  if (internal::ShouldRecord({&x})) {
    ImplPtr xi = x.impl(), oi = out.impl();
    internal::Record(out, {xi.get()}, [xi, oi, factor]() {
      float* gx = internal::GradOf(xi);
      const float* g = oi->grad;
      internal::ParallelFor(oi->shape.numel(), internal::kElementwiseGrain,
                            [&](int64_t s, int64_t e) {
                              for (int64_t i = s; i < e; ++i) gx[i] += g[i] * factor;
                            });
    });
  }
  return out;
}

}  // namespace

Shape BroadcastShape(const Shape& a, const Shape& b) {
  const int rank = std::max(a.rank(), b.rank());
  int64_t dims[kMaxRank];
  for (int i = 0; i < rank; ++i) {
    const int ia = i - (rank - a.rank());
    const int ib = i - (rank - b.rank());
    const int64_t da = ia >= 0 ? a.dim(ia) : 1;
    const int64_t db = ib >= 0 ? b.dim(ib) : 1;
    WLA3_CHECK(da == db || da == 1 || db == 1)
        << "shapes " << a.ToString() << " and " << b.ToString() << " do not broadcast";
    dims[i] = da == 1 ? db : da;
  }
  return Shape(dims, rank);
}

Tensor Add(const Tensor& a, const Tensor& b) { return Binary<BinaryOp::kAdd>(a, b); }
Tensor Sub(const Tensor& a, const Tensor& b) { return Binary<BinaryOp::kSub>(a, b); }
Tensor Mul(const Tensor& a, const Tensor& b) { return Binary<BinaryOp::kMul>(a, b); }
Tensor Div(const Tensor& a, const Tensor& b) { return Binary<BinaryOp::kDiv>(a, b); }

Tensor Scale(const Tensor& x, float factor) { return Affine(x, factor, 0.0f); }
Tensor AddScalar(const Tensor& x, float value) { return Affine(x, 1.0f, value); }
Tensor Neg(const Tensor& x) { return Affine(x, -1.0f, 0.0f); }

}  // namespace wla3::tensor
