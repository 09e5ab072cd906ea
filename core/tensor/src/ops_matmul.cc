// Batched matrix products and the fused linear layer.
#include <Eigen/Core>
#include <cstring>

#include "gemm.h"
#include "tensor_impl.h"
#include "unary_kernels.h"
#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {

using internal::Gemm;
using internal::ImplPtr;

struct MatDims {
  int64_t batch, rows, cols;  // stored rows x cols per batch entry
};
MatDims DimsOf(const Shape& s) {
  WLA3_CHECK_GE(s.rank(), 2) << "matmul operand " << s.ToString();
  return {s.numel() / (s.dim(-1) * s.dim(-2)), s.dim(-2), s.dim(-1)};
}

// Runs fn(i) for every batch entry, threading over entries when each is small (Eigen
// threads large single products itself).
template <typename Fn>
void ForBatch(int64_t batch, int64_t flops_per_entry, Fn&& fn) {
  if (batch > 1 && flops_per_entry < (int64_t{1} << 22)) {
    internal::ParallelFor(batch, 1, [&](int64_t s, int64_t e) {
      for (int64_t i = s; i < e; ++i) fn(i);
    });
  } else {
    for (int64_t i = 0; i < batch; ++i) fn(i);
  }
}

// out = x W^T + bias. The bias rows are written first and the product accumulated onto
// them: Eigen's "C = A B" zeroes C before accumulating anyway, so the bias costs no
// extra pass over the output.
void LinearForward(const float* x, const float* w, const float* bias, float* out, int64_t n,
                   int64_t in, int64_t outf) {
  if (bias == nullptr) {
    Gemm(x, n, in, false, w, outf, in, true, out, false);
    return;
  }
  internal::ParallelFor(n, 256, [&](int64_t s, int64_t e) {
    const Eigen::Map<const Eigen::ArrayXf> b(bias, outf);
    for (int64_t r = s; r < e; ++r) Eigen::Map<Eigen::ArrayXf>(out + r * outf, outf) = b;
  });
  Gemm(x, n, in, false, w, outf, in, true, out, true);
}

// bias_grad += column sums of g (rows x cols), in fixed order so that results do not
// depend on the thread count.
void AccumulateBiasGrad(float* bias_grad, const float* g, int64_t rows, int64_t cols) {
  Eigen::Map<Eigen::ArrayXf> bg(bias_grad, cols);
  for (int64_t r = 0; r < rows; ++r) bg += Eigen::Map<const Eigen::ArrayXf>(g + r * cols, cols);
}

// Backward of y = x W^T + b given dy (n x out).
void LinearBackward(const ImplPtr& xi, const ImplPtr& wi, const ImplPtr& bi, const float* dy,
                    int64_t n, int64_t in, int64_t out) {
  if (float* gx = internal::GradOf(xi)) Gemm(dy, n, out, false, wi->data, out, in, false, gx, true);
  if (float* gw = internal::GradOf(wi)) Gemm(dy, n, out, true, xi->data, n, in, false, gw, true);
  if (bi) {
    if (float* gb = internal::GradOf(bi)) AccumulateBiasGrad(gb, dy, n, out);
  }
}

Shape LinearOutShape(const Tensor& x, const Tensor& weight, const Tensor& bias) {
  WLA3_CHECK_EQ(weight.rank(), 2) << "Linear weight " << weight.shape().ToString();
  WLA3_CHECK(x.rank() >= 1 && x.dim(-1) == weight.dim(1))
      << "Linear: x " << x.shape().ToString() << " vs weight " << weight.shape().ToString();
  if (bias.defined()) {
    WLA3_CHECK(bias.rank() == 1 && bias.dim(0) == weight.dim(0))
        << "Linear bias " << bias.shape().ToString();
  }
  Shape s = x.shape();
  s.set_dim(-1, weight.dim(0));
  return s;
}

}  // namespace

Tensor MatMul(const Tensor& a, const Tensor& b, bool transpose_a, bool transpose_b) {
  const MatDims da = DimsOf(a.shape());
  const MatDims db = DimsOf(b.shape());
  const bool shared_b = b.rank() == 2;
  if (!shared_b) {
    WLA3_CHECK(a.rank() == b.rank() && da.batch == db.batch)
        << "MatMul batch dims: " << a.shape().ToString() << " vs " << b.shape().ToString();
    for (int i = 0; i + 2 < a.rank(); ++i) WLA3_CHECK_EQ(a.dim(i), b.dim(i));
  }
  const int64_t m = transpose_a ? da.cols : da.rows;
  const int64_t k = transpose_a ? da.rows : da.cols;
  const int64_t kb = transpose_b ? db.cols : db.rows;
  const int64_t n = transpose_b ? db.rows : db.cols;
  WLA3_CHECK_EQ(k, kb) << "MatMul inner dims: " << a.shape().ToString() << " x "
                       << b.shape().ToString();
  Shape out_shape = a.shape();
  out_shape.set_dim(-2, m);
  out_shape.set_dim(-1, n);
  Tensor out = internal::NewTensor(out_shape);
  const int64_t sa = da.rows * da.cols, sb = shared_b ? 0 : db.rows * db.cols, so = m * n;
  // A shared right operand with an untransposed left one is one tall GEMM.
  const bool fold = shared_b && !transpose_a;
  if (fold) {
    Gemm(a.data(), da.batch * da.rows, da.cols, false, b.data(), db.rows, db.cols, transpose_b,
         out.data(), false);
  } else {
    const float* pa = a.data();
    const float* pb = b.data();
    float* po = out.data();
    ForBatch(da.batch, 2 * m * n * k, [&](int64_t i) {
      Gemm(pa + i * sa, da.rows, da.cols, transpose_a, pb + i * sb, db.rows, db.cols, transpose_b,
           po + i * so, false);
    });
  }
  if (internal::ShouldRecord({&a, &b})) {
    ImplPtr ai = a.impl(), bi = b.impl(), oi = out.impl();
    internal::Record(out, {ai.get(), bi.get()}, [=]() {
      const float* g = oi->grad;
      float* ga = internal::GradOf(ai);
      float* gb = internal::GradOf(bi);
      if (fold) {
        // C = A op(B), A: (batch*rows) x K.
        const int64_t rows = da.batch * da.rows;
        if (ga) Gemm(g, rows, n, false, bi->data, db.rows, db.cols, !transpose_b, ga, true);
        if (gb) {
          if (!transpose_b) {
            Gemm(ai->data, rows, da.cols, true, g, rows, n, false, gb, true);
          } else {
            Gemm(g, rows, n, true, ai->data, rows, da.cols, false, gb, true);
          }
        }
        return;
      }
      ForBatch(da.batch, 4 * m * n * k, [&](int64_t i) {
        const float* gi = g + i * so;
        const float* ap = ai->data + i * sa;
        const float* bp = bi->data + i * sb;
        if (ga) {
          // dA = dC op(B)^T, or its transpose when A was transposed.
          if (!transpose_a) {
            Gemm(gi, m, n, false, bp, db.rows, db.cols, !transpose_b, ga + i * sa, true);
          } else {
            Gemm(bp, db.rows, db.cols, transpose_b, gi, m, n, true, ga + i * sa, true);
          }
        }
        if (gb && !shared_b) {
          if (!transpose_b) {
            Gemm(ap, da.rows, da.cols, !transpose_a, gi, m, n, false, gb + i * sb, true);
          } else {
            Gemm(gi, m, n, true, ap, da.rows, da.cols, transpose_a, gb + i * sb, true);
          }
        }
      });
      if (gb && shared_b) {
        // Sum over batch entries in order (race-free, thread-count independent).
        for (int64_t i = 0; i < da.batch; ++i) {
          const float* gi = g + i * so;
          const float* ap = ai->data + i * sa;
          if (!transpose_b) {
            Gemm(ap, da.rows, da.cols, !transpose_a, gi, m, n, false, gb, true);
          } else {
            Gemm(gi, m, n, true, ap, da.rows, da.cols, transpose_a, gb, true);
          }
        }
      }
    });
  }
  return out;
}

Tensor Linear(const Tensor& x, const Tensor& weight, const Tensor& bias) {
  const Shape out_shape = LinearOutShape(x, weight, bias);
  const int64_t n = x.shape().rows(), in = weight.dim(1), outf = weight.dim(0);
  Tensor out = internal::NewTensor(out_shape);
  LinearForward(x.data(), weight.data(), bias.defined() ? bias.data() : nullptr, out.data(), n, in,
                outf);
  if (internal::ShouldRecord({&x, &weight, &bias})) {
    ImplPtr xi = x.impl(), wi = weight.impl(), oi = out.impl();
    ImplPtr bi = bias.defined() ? bias.impl() : nullptr;
    internal::Record(out, {xi.get(), wi.get(), bi.get()},
                     [=]() { LinearBackward(xi, wi, bi, oi->grad, n, in, outf); });
  }
  return out;
}

Tensor LinearGelu(const Tensor& x, const Tensor& weight, const Tensor& bias) {
  const Shape out_shape = LinearOutShape(x, weight, bias);
  const int64_t n = x.shape().rows(), in = weight.dim(1), outf = weight.dim(0);
  const bool record = internal::ShouldRecord({&x, &weight, &bias});
  // The pre-activation is kept for the backward rule only when recording.
  Tensor pre = internal::NewTensor(out_shape);
  Tensor out = internal::NewTensor(out_shape);
  LinearForward(x.data(), weight.data(), bias.defined() ? bias.data() : nullptr, pre.data(), n, in,
                outf);
  const float* pz = pre.data();
  float* py = out.data();
  internal::ParallelFor(n * outf, internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
    Eigen::Map<Eigen::ArrayXf>(py + s, e - s) =
        internal::GeluForward(Eigen::Map<const Eigen::ArrayXf>(pz + s, e - s));
  });
  if (record) {
    ImplPtr xi = x.impl(), wi = weight.impl(), oi = out.impl(), zi = pre.impl();
    ImplPtr bi = bias.defined() ? bias.impl() : nullptr;
    internal::Record(out, {xi.get(), wi.get(), bi.get()}, [=]() {
      // dz = dy * gelu'(z), computed into the pre-activation buffer (no longer needed).
      const float* g = oi->grad;
      float* z = zi->data;
      internal::ParallelFor(n * outf, internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
        Eigen::Map<Eigen::ArrayXf> zz(z + s, e - s);
        zz = Eigen::Map<const Eigen::ArrayXf>(g + s, e - s) * internal::GeluDerivative(zz);
      });
      LinearBackward(xi, wi, bi, z, n, in, outf);
    });
  }
  return out;
}

}  // namespace wla3::tensor
