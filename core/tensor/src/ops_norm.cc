// Softmax, log-softmax and layer norm over the last axis, parallel over rows.
#include <Eigen/Core>
#include <cmath>

#include "tensor_impl.h"
#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {

using internal::ImplPtr;
using Arr = Eigen::Map<Eigen::ArrayXf>;
using CArr = Eigen::Map<const Eigen::ArrayXf>;

// Rows per thread chunk so that a chunk holds at least ~8K elements.
int64_t RowGrain(int64_t cols) { return std::max<int64_t>(1, 8192 / std::max<int64_t>(cols, 1)); }

}  // namespace

Tensor Softmax(const Tensor& x) {
  WLA3_CHECK_GE(x.rank(), 1);
  const int64_t rows = x.shape().rows(), cols = x.shape().cols();
  Tensor out = internal::NewTensor(x.shape());
  const float* px = x.data();
  float* py = out.data();
  internal::ParallelFor(rows, RowGrain(cols), [&](int64_t s, int64_t e) {
    for (int64_t r = s; r < e; ++r) {
      CArr v(px + r * cols, cols);
      Arr y(py + r * cols, cols);
      y = (v - v.maxCoeff()).exp();
      y /= y.sum();
    }
  });
  if (internal::ShouldRecord({&x})) {
    ImplPtr xi = x.impl(), oi = out.impl();
    internal::Record(out, {xi.get()}, [xi, oi, rows, cols]() {
      float* gx = internal::GradOf(xi);
      const float* g = oi->grad;
      const float* py = oi->data;
      internal::ParallelFor(rows, RowGrain(cols), [&](int64_t s, int64_t e) {
        for (int64_t r = s; r < e; ++r) {
          CArr y(py + r * cols, cols), gy(g + r * cols, cols);
          const float dot = (y * gy).sum();
          Arr(gx + r * cols, cols) += y * (gy - dot);
        }
      });
    });
  }
  return out;
}

Tensor LogSoftmax(const Tensor& x) {
  WLA3_CHECK_GE(x.rank(), 1);
  const int64_t rows = x.shape().rows(), cols = x.shape().cols();
  Tensor out = internal::NewTensor(x.shape());
  const float* px = x.data();
  float* py = out.data();
  internal::ParallelFor(rows, RowGrain(cols), [&](int64_t s, int64_t e) {
    for (int64_t r = s; r < e; ++r) {
      CArr v(px + r * cols, cols);
      const float m = v.maxCoeff();
      const float lse = m + std::log((v - m).exp().sum());
      Arr(py + r * cols, cols) = v - lse;
    }
  });
  if (internal::ShouldRecord({&x})) {
    ImplPtr xi = x.impl(), oi = out.impl();
    internal::Record(out, {xi.get()}, [xi, oi, rows, cols]() {
      float* gx = internal::GradOf(xi);
      const float* g = oi->grad;
      const float* py = oi->data;
      internal::ParallelFor(rows, RowGrain(cols), [&](int64_t s, int64_t e) {
        for (int64_t r = s; r < e; ++r) {
          CArr y(py + r * cols, cols), gy(g + r * cols, cols);
          Arr(gx + r * cols, cols) += gy - y.exp() * gy.sum();
        }
      });
    });
  }
  return out;
}

Tensor LayerNorm(const Tensor& x, const Tensor& gamma, const Tensor& beta, float eps) {
  WLA3_CHECK_GE(x.rank(), 1);
  const int64_t rows = x.shape().rows(), d = x.shape().cols();
  if (gamma.defined()) {
    WLA3_CHECK(gamma.rank() == 1 && gamma.dim(0) == d)
        << "LayerNorm gamma " << gamma.shape().ToString();
  }
  if (beta.defined()) {
    WLA3_CHECK(beta.rank() == 1 && beta.dim(0) == d)
        << "LayerNorm beta " << beta.shape().ToString();
  }
  const bool record = internal::ShouldRecord({&x, &gamma, &beta});
  Tensor out = internal::NewTensor(x.shape());
  // Per-row mean and 1/std, kept for the backward rule.
  Tensor stats = internal::NewTensor(Shape{rows, 2});
  const float* px = x.data();
  const float* pg = gamma.defined() ? gamma.data() : nullptr;
  const float* pb = beta.defined() ? beta.data() : nullptr;
  float* py = out.data();
  float* ps = stats.data();
  internal::ParallelFor(rows, RowGrain(d), [&](int64_t s, int64_t e) {
    for (int64_t r = s; r < e; ++r) {
      CArr v(px + r * d, d);
      const float mean = v.mean();
      const float var = (v - mean).square().mean();
      const float rstd = 1.0f / std::sqrt(var + eps);
      Arr y(py + r * d, d);
      y = (v - mean) * rstd;
      if (pg) y *= CArr(pg, d);
      if (pb) y += CArr(pb, d);
      ps[2 * r] = mean;
      ps[2 * r + 1] = rstd;
    }
  });
  if (record) {
    ImplPtr xi = x.impl(), oi = out.impl(), si = stats.impl();
    ImplPtr gi = gamma.defined() ? gamma.impl() : nullptr;
    ImplPtr bi = beta.defined() ? beta.impl() : nullptr;
    internal::Record(out, {xi.get(), gi.get(), bi.get()}, [=]() {
      const float* g = oi->grad;
      const float* px = xi->data;
      const float* ps = si->data;
      const float* pg = gi ? gi->data : nullptr;
      if (float* gx = internal::GradOf(xi)) {
        internal::ParallelFor(rows, RowGrain(d), [&](int64_t s, int64_t e) {
          Eigen::ArrayXf xhat(d), dxhat(d);
          for (int64_t r = s; r < e; ++r) {
            const float mean = ps[2 * r], rstd = ps[2 * r + 1];
            xhat = (CArr(px + r * d, d) - mean) * rstd;
            dxhat = CArr(g + r * d, d);
            if (pg) dxhat *= CArr(pg, d);
            const float m1 = dxhat.mean();
            const float m2 = (dxhat * xhat).mean();
            Arr(gx + r * d, d) += rstd * (dxhat - m1 - xhat * m2);
          }
        });
      }
      float* gg = gi ? internal::GradOf(gi) : nullptr;
      float* gb = bi ? internal::GradOf(bi) : nullptr;
      if (gg || gb) {
        // Row order is fixed so the parameter gradients do not depend on threads.
        Eigen::ArrayXf xhat(d);
        for (int64_t r = 0; r < rows; ++r) {
          CArr gy(g + r * d, d);
          if (gg) {
            xhat = (CArr(px + r * d, d) - ps[2 * r]) * ps[2 * r + 1];
            Arr(gg, d) += gy * xhat;
          }
          if (gb) Arr(gb, d) += gy;
        }
      }
    });
  }
  return out;
}

}  // namespace wla3::tensor
