// Sums and means over axes.
#include <vector>

#include "tensor_impl.h"
#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {

using internal::ImplPtr;

// Calls fn(i, o) for every element i of `shape` (row-major) with o its offset in a
// tensor broadcast over it with strides `st`.
template <typename Fn>
void ForEachReduced(const internal::Strided4& st, Fn&& fn) {
  const auto& d = st.dims;
  int64_t i = 0;
  for (int64_t i0 = 0; i0 < d[0]; ++i0)
    for (int64_t i1 = 0; i1 < d[1]; ++i1)
      for (int64_t i2 = 0; i2 < d[2]; ++i2) {
        const int64_t base = i0 * st.strides[0] + i1 * st.strides[1] + i2 * st.strides[2];
        for (int64_t i3 = 0; i3 < d[3]; ++i3, ++i) fn(i, base + i3 * st.strides[3]);
      }
}

Tensor Reduce(const Tensor& x, const std::vector<int>& axes, bool keepdim, bool mean) {
  Shape kept = x.shape();
  std::array<bool, kMaxRank> reduced{};
  for (int axis : axes) {
    const int a = x.shape().NormalizeAxis(axis);
    WLA3_CHECK(!reduced[a]) << "axis " << a << " listed twice";
    reduced[a] = true;
    kept.set_dim(a, 1);
  }
  int64_t dims[kMaxRank];
  int rank = 0;
  for (int i = 0; i < x.rank(); ++i) {
    if (keepdim || !reduced[i]) dims[rank++] = kept.dim(i);
  }
  const Shape out_shape(dims, rank);
  const int64_t count = kept.numel() == 0 ? 0 : x.numel() / kept.numel();
  const float factor = mean ? (count > 0 ? 1.0f / float(count) : 0.0f) : 1.0f;
  const auto st = internal::BroadcastStrides(kept, x.shape());
  std::vector<double> acc(size_t(kept.numel()), 0.0);
  const float* px = x.data();
  ForEachReduced(st, [&](int64_t i, int64_t o) { acc[size_t(o)] += px[i]; });
  Tensor out = internal::NewTensor(out_shape);
  for (size_t o = 0; o < acc.size(); ++o) out.data()[o] = float(acc[o] * factor);
  if (internal::ShouldRecord({&x})) {
    ImplPtr xi = x.impl(), oi = out.impl();
    internal::Record(out, {xi.get()}, [xi, oi, st, factor]() {
      float* gx = internal::GradOf(xi);
      const float* g = oi->grad;
      ForEachReduced(st, [&](int64_t i, int64_t o) { gx[i] += g[o] * factor; });
    });
  }
  return out;
}

std::vector<int> AllAxes(const Tensor& x) {
  std::vector<int> axes;
  for (int i = 0; i < x.rank(); ++i) axes.push_back(i);
  return axes;
}

}  // namespace

Tensor Sum(const Tensor& x, const std::vector<int>& axes, bool keepdim) {
  return Reduce(x, axes, keepdim, false);
}
Tensor Mean(const Tensor& x, const std::vector<int>& axes, bool keepdim) {
  return Reduce(x, axes, keepdim, true);
}
Tensor SumAll(const Tensor& x) { return Reduce(x, AllAxes(x), false, false); }
Tensor MeanAll(const Tensor& x) { return Reduce(x, AllAxes(x), false, true); }

}  // namespace wla3::tensor
