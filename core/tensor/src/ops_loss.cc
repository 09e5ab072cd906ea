// Seeded random masks and noise, losses, and the Gaussian helpers of the VAE-style
// latent-action model.
#include <cmath>

#include "tensor_impl.h"
#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {
using internal::ImplPtr;
}  // namespace

Tensor DropoutMask(const Shape& shape, float p, uint64_t seed) {
  WLA3_CHECK(p >= 0.0f && p < 1.0f) << "dropout probability " << p << " not in [0, 1)";
  Tensor mask = internal::NewTensor(shape);
  const float keep_value = 1.0f / (1.0f - p);
  float* pm = mask.data();
  internal::ParallelFor(mask.numel(), internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
    for (int64_t i = s; i < e; ++i) {
      pm[i] = CounterUniform(seed, uint64_t(i)) < p ? 0.0f : keep_value;
    }
  });
  return mask;
}

Tensor Dropout(const Tensor& x, float p, uint64_t seed) {
  if (p == 0.0f) return x;
  return Mul(x, DropoutMask(x.shape(), p, seed));
}

Tensor NormalNoise(const Shape& shape, uint64_t seed) {
  Tensor out = internal::NewTensor(shape);
  float* po = out.data();
  internal::ParallelFor(out.numel(), internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
    for (int64_t i = s; i < e; ++i) {
      // Box-Muller on two counter-based uniforms; 1 - u keeps the log finite.
      const double u1 = 1.0 - double(HashCounter(seed, 2 * uint64_t(i)) >> 11) * 0x1p-53;
      const double u2 = double(HashCounter(seed, 2 * uint64_t(i) + 1) >> 11) * 0x1p-53;
      po[i] = float(std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2));
    }
  });
  return out;
}

Tensor RandomNormal(const Shape& shape, Rng& rng, float stddev) {
  Tensor out = internal::NewTensor(shape);
  for (int64_t i = 0; i < out.numel(); ++i) out.data()[i] = rng.Normal() * stddev;
  return out;
}

Tensor RandomUniform(const Shape& shape, Rng& rng, float low, float high) {
  Tensor out = internal::NewTensor(shape);
  for (int64_t i = 0; i < out.numel(); ++i) out.data()[i] = low + (high - low) * rng.Uniform();
  return out;
}

Tensor MseLoss(const Tensor& pred, const Tensor& target) {
  WLA3_CHECK(pred.shape() == target.shape())
      << "MseLoss " << pred.shape().ToString() << " vs " << target.shape().ToString();
  const int64_t n = pred.numel();
  const float* pp = pred.data();
  const float* pt = target.data();
  double acc = 0.0;
  for (int64_t i = 0; i < n; ++i) {
    const double diff = double(pp[i]) - double(pt[i]);
    acc += diff * diff;
  }
  Tensor out = internal::NewTensor(Shape());
  out.data()[0] = n > 0 ? float(acc / double(n)) : 0.0f;
  if (internal::ShouldRecord({&pred, &target})) {
    ImplPtr pi = pred.impl(), ti = target.impl(), oi = out.impl();
    internal::Record(out, {pi.get(), ti.get()}, [pi, ti, oi, n]() {
      const float f = n > 0 ? 2.0f * oi->grad[0] / float(n) : 0.0f;
      float* gp = internal::GradOf(pi);
      float* gt = internal::GradOf(ti);
      const float* pp = pi->data;
      const float* pt = ti->data;
      internal::ParallelFor(n, internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
        for (int64_t i = s; i < e; ++i) {
          const float d = f * (pp[i] - pt[i]);
          if (gp) gp[i] += d;
          if (gt) gt[i] -= d;
        }
      });
    });
  }
  return out;
}

Tensor MaskedSquaredErrorSum(const Tensor& pred, const Tensor& target, const Tensor& mask) {
  return SumAll(Mul(Square(Sub(pred, target)), mask.Detach()));
}

Tensor MaskedMse(const Tensor& pred, const Tensor& target, const Tensor& mask, float denominator) {
  WLA3_CHECK_GT(denominator, 0.0f) << "MaskedMse denominator";
  return Scale(MaskedSquaredErrorSum(pred, target, mask), 1.0f / denominator);
}

double MaskCount(const Tensor& mask, const Shape& shape) {
  const auto st = internal::BroadcastStrides(mask.shape(), shape);
  double count = 0.0;
  const float* pm = mask.data();
  for (int64_t i0 = 0; i0 < st.dims[0]; ++i0)
    for (int64_t i1 = 0; i1 < st.dims[1]; ++i1)
      for (int64_t i2 = 0; i2 < st.dims[2]; ++i2)
        for (int64_t i3 = 0; i3 < st.dims[3]; ++i3) {
          count +=
              pm[i0 * st.strides[0] + i1 * st.strides[1] + i2 * st.strides[2] + i3 * st.strides[3]];
        }
  return count;
}

Tensor MaskedMse(const Tensor& pred, const Tensor& target, const Tensor& mask) {
  const double count = MaskCount(mask, pred.shape());
  if (count <= 0.0) return Scale(MaskedSquaredErrorSum(pred, target, mask), 0.0f);
  return MaskedMse(pred, target, mask, float(count));
}

Tensor CosineSimilarity(const Tensor& a, const Tensor& b, float eps) {
  WLA3_CHECK(a.shape() == b.shape() && a.rank() >= 1)
      << "CosineSimilarity " << a.shape().ToString() << " vs " << b.shape().ToString();
  const int64_t rows = a.shape().rows(), d = a.shape().cols();
  int64_t dims[kMaxRank];
  for (int i = 0; i + 1 < a.rank(); ++i) dims[i] = a.dim(i);
  Tensor out = internal::NewTensor(Shape(dims, a.rank() - 1));
  // Per row: dot, |a|^2, |b|^2, denominator.
  Tensor stats = internal::NewTensor(Shape{rows, 4});
  const float* pa = a.data();
  const float* pb = b.data();
  float* ps = stats.data();
  for (int64_t r = 0; r < rows; ++r) {
    double dot = 0, na = 0, nb = 0;
    for (int64_t j = 0; j < d; ++j) {
      const double x = pa[r * d + j], y = pb[r * d + j];
      dot += x * y;
      na += x * x;
      nb += y * y;
    }
    const double denom = std::sqrt(std::max(na * nb, double(eps) * double(eps)));
    ps[4 * r] = float(dot);
    ps[4 * r + 1] = float(na);
    ps[4 * r + 2] = float(nb);
    ps[4 * r + 3] = float(denom);
    out.data()[r] = float(dot / denom);
  }
  if (internal::ShouldRecord({&a, &b})) {
    ImplPtr ai = a.impl(), bi = b.impl(), oi = out.impl(), si = stats.impl();
    internal::Record(out, {ai.get(), bi.get()}, [ai, bi, oi, si, rows, d, eps]() {
      float* ga = internal::GradOf(ai);
      float* gb = internal::GradOf(bi);
      const float* s = si->data;
      for (int64_t r = 0; r < rows; ++r) {
        const float g = oi->grad[r];
        const float dot = s[4 * r], na = s[4 * r + 1], nb = s[4 * r + 2], den = s[4 * r + 3];
        const float cos = dot / den;
        // When the denominator is clamped at eps it is a constant.
        const bool clamped = double(na) * nb < double(eps) * eps;
        const float* xa = ai->data + r * d;
        const float* xb = bi->data + r * d;
        for (int64_t j = 0; j < d; ++j) {
          if (ga) ga[r * d + j] += g * (xb[j] / den - (clamped ? 0.0f : cos * xa[j] / na));
          if (gb) gb[r * d + j] += g * (xa[j] / den - (clamped ? 0.0f : cos * xb[j] / nb));
        }
      }
    });
  }
  return out;
}

Tensor GaussianKlToStandardNormal(const Tensor& mu, const Tensor& logvar) {
  WLA3_CHECK(mu.shape() == logvar.shape())
      << "KL: mu " << mu.shape().ToString() << " vs logvar " << logvar.shape().ToString();
  Tensor terms = Sub(Add(Exp(logvar), Square(mu)), AddScalar(logvar, 1.0f));
  return Scale(Sum(terms, {-1}), 0.5f);
}

Tensor Reparameterize(const Tensor& mu, const Tensor& logvar, const Tensor& noise) {
  WLA3_CHECK(mu.shape() == logvar.shape() && mu.shape() == noise.shape())
      << "Reparameterize shapes " << mu.shape().ToString() << ", " << logvar.shape().ToString()
      << ", " << noise.shape().ToString();
  return Add(mu, Mul(Exp(Scale(logvar, 0.5f)), noise.Detach()));
}

}  // namespace wla3::tensor
