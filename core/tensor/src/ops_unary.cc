// Element-wise unary math and activations, vectorised with Eigen's packet math
// (exp, log, tanh, erf have SIMD implementations for float).
#include <Eigen/Core>
#include <unsupported/Eigen/SpecialFunctions>

#include "tensor_impl.h"
#include "unary_kernels.h"
#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {

using internal::ImplPtr;
using Arr = Eigen::Map<Eigen::ArrayXf>;
using CArr = Eigen::Map<const Eigen::ArrayXf>;

// Forward: fwd(x_chunk) -> y_chunk expression. Backward: bwd(x, y, g) -> gx increment.
// Both are applied chunk-wise over threads.
template <typename Fwd, typename Bwd>
Tensor Unary(const Tensor& x, Fwd fwd, Bwd bwd) {
  Tensor out = internal::NewTensor(x.shape());
  const float* px = x.data();
  float* py = out.data();
  internal::ParallelFor(x.numel(), internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
    Arr(py + s, e - s) = fwd(CArr(px + s, e - s));
  });
  if (internal::ShouldRecord({&x})) {
    ImplPtr xi = x.impl(), oi = out.impl();
    internal::Record(out, {xi.get()}, [xi, oi, bwd]() {
      float* gx = internal::GradOf(xi);
      const float* g = oi->grad;
      const float* px = xi->data;
      const float* py = oi->data;
      internal::ParallelFor(
          oi->shape.numel(), internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
            const int64_t n = e - s;
            Arr(gx + s, n) += bwd(CArr(px + s, n), CArr(py + s, n), CArr(g + s, n));
          });
    });
  }
  return out;
}

}  // namespace

Tensor Exp(const Tensor& x) {
  return Unary(
      x, [](const CArr& v) { return v.exp(); },
      [](const CArr&, const CArr& y, const CArr& g) { return g * y; });
}

Tensor Log(const Tensor& x) {
  return Unary(
      x, [](const CArr& v) { return v.log(); },
      [](const CArr& v, const CArr&, const CArr& g) { return g / v; });
}

Tensor Sqrt(const Tensor& x) {
  return Unary(
      x, [](const CArr& v) { return v.sqrt(); },
      [](const CArr&, const CArr& y, const CArr& g) { return 0.5f * g / y; });
}

Tensor Square(const Tensor& x) {
  return Unary(
      x, [](const CArr& v) { return v.square(); },
      [](const CArr& v, const CArr&, const CArr& g) { return 2.0f * g * v; });
}

Tensor Relu(const Tensor& x) {
  return Unary(
      x, [](const CArr& v) { return v.max(0.0f); },
      [](const CArr& v, const CArr&, const CArr& g) { return (v > 0.0f).select(g, 0.0f); });
}

Tensor Gelu(const Tensor& x) {
  return Unary(
      x, [](const CArr& v) { return internal::GeluForward(v); },
      [](const CArr& v, const CArr&, const CArr& g) { return g * internal::GeluDerivative(v); });
}

Tensor Silu(const Tensor& x) {
  return Unary(
      x, [](const CArr& v) { return v * internal::SigmoidOf(v); },
      [](const CArr& v, const CArr&, const CArr& g) {
        const Eigen::ArrayXf s = internal::SigmoidOf(v);
        return (g * s * (1.0f + v * (1.0f - s))).eval();
      });
}

Tensor Tanh(const Tensor& x) {
  return Unary(
      x, [](const CArr& v) { return v.tanh(); },
      [](const CArr&, const CArr& y, const CArr& g) { return g * (1.0f - y.square()); });
}

Tensor Sigmoid(const Tensor& x) {
  return Unary(
      x, [](const CArr& v) { return internal::SigmoidOf(v); },
      [](const CArr&, const CArr& y, const CArr& g) { return g * y * (1.0f - y); });
}

}  // namespace wla3::tensor
