// Shape ops: reshape (aliasing), permute, concat, slice, index-select, patchify.
#include <algorithm>
#include <cstring>

#include "tensor_impl.h"
#include "wla3/tensor/ops.h"

namespace wla3::tensor {
namespace {

using internal::ImplPtr;

int64_t Prod(const Shape& s, int begin, int end) {
  int64_t p = 1;
  for (int i = begin; i < end; ++i) p *= s.dim(i);
  return p;
}

// Records `gx[i] += g[i]` for ops whose output is the input re-indexed one-to-one by
// map(out_index) -> in_index.
template <typename Map>
void RecordGather(Tensor& out, const Tensor& x, Map map) {
  ImplPtr xi = x.impl(), oi = out.impl();
  internal::Record(out, {xi.get()}, [xi, oi, map]() {
    float* gx = internal::GradOf(xi);
    const float* g = oi->grad;
    const int64_t n = oi->shape.numel();
    for (int64_t o = 0; o < n; ++o) gx[map(o)] += g[o];
  });
}

}  // namespace

Tensor Reshape(const Tensor& x, const Shape& shape) {
  WLA3_CHECK_EQ(x.numel(), shape.numel())
      << "Reshape " << x.shape().ToString() << " to " << shape.ToString();
  auto impl = std::make_shared<internal::TensorImpl>();
  impl->shape = shape;
  impl->data_owner = x.impl()->data_owner;
  impl->data = x.impl()->data;
  Tensor out(std::move(impl));
  if (internal::ShouldRecord({&x})) {
    ImplPtr xi = x.impl(), oi = out.impl();
    internal::Record(out, {xi.get()}, [xi, oi]() {
      float* gx = internal::GradOf(xi);
      const float* g = oi->grad;
      const int64_t n = oi->shape.numel();
      for (int64_t i = 0; i < n; ++i) gx[i] += g[i];
    });
  }
  return out;
}

Tensor Permute(const Tensor& x, const std::vector<int>& perm) {
  const int rank = x.rank();
  WLA3_CHECK_EQ(int(perm.size()), rank) << "Permute of " << x.shape().ToString();
  std::array<bool, kMaxRank> seen{};
  int64_t dims[kMaxRank];
  for (int i = 0; i < rank; ++i) {
    const int p = x.shape().NormalizeAxis(perm[i]);
    WLA3_CHECK(!seen[p]) << "Permute: axis " << p << " repeated";
    seen[p] = true;
    dims[i] = x.dim(p);
  }
  const Shape out_shape(dims, rank);
  // Input strides of each output axis, padded to rank 4.
  std::array<int64_t, 4> in_strides_of_out{0, 0, 0, 0};
  std::array<int64_t, 4> out_dims = internal::Pad4(out_shape);
  {
    std::array<int64_t, kMaxRank> in_strides{};
    int64_t st = 1;
    for (int i = rank - 1; i >= 0; --i) {
      in_strides[i] = st;
      st *= x.dim(i);
    }
    for (int i = 0; i < rank; ++i) {
      in_strides_of_out[4 - rank + i] = in_strides[x.shape().NormalizeAxis(perm[i])];
    }
  }
  auto map = [out_dims, in_strides_of_out](int64_t o) {
    int64_t off = 0;
    for (int i = 3; i >= 0; --i) {
      off += (o % out_dims[i]) * in_strides_of_out[i];
      o /= out_dims[i];
    }
    return off;
  };
  Tensor out = internal::NewTensor(out_shape);
  const float* px = x.data();
  float* po = out.data();
  const int64_t n = out.numel();
  internal::ParallelFor(n, internal::kElementwiseGrain, [&](int64_t s, int64_t e) {
    for (int64_t o = s; o < e; ++o) po[o] = px[map(o)];
  });
  if (internal::ShouldRecord({&x})) RecordGather(out, x, map);
  return out;
}

Tensor Transpose(const Tensor& x, int axis0, int axis1) {
  std::vector<int> perm(size_t(x.rank()));
  for (int i = 0; i < x.rank(); ++i) perm[size_t(i)] = i;
  std::swap(perm[size_t(x.shape().NormalizeAxis(axis0))],
            perm[size_t(x.shape().NormalizeAxis(axis1))]);
  return Permute(x, perm);
}

Tensor Concat(const std::vector<Tensor>& xs, int axis) {
  WLA3_CHECK(!xs.empty()) << "Concat of nothing";
  const Shape& first = xs[0].shape();
  const int a = first.NormalizeAxis(axis);
  Shape out_shape = first;
  int64_t total = 0;
  for (const Tensor& t : xs) {
    WLA3_CHECK_EQ(t.rank(), first.rank()) << "Concat ranks";
    for (int i = 0; i < first.rank(); ++i) {
      WLA3_CHECK(i == a || t.dim(i) == first.dim(i))
          << "Concat: " << t.shape().ToString() << " vs " << first.ToString();
    }
    total += t.dim(a);
  }
  out_shape.set_dim(a, total);
  const int64_t outer = Prod(first, 0, a);
  const int64_t after = Prod(first, a + 1, first.rank());
  const int64_t out_row = total * after;
  Tensor out = internal::NewTensor(out_shape);
  int64_t col = 0;
  std::vector<int64_t> offsets;
  for (const Tensor& t : xs) {
    const int64_t row = t.dim(a) * after;
    for (int64_t o = 0; o < outer; ++o) {
      std::memcpy(out.data() + o * out_row + col, t.data() + o * row, size_t(row) * 4);
    }
    offsets.push_back(col);
    col += row;
  }
  bool record = false;
  for (const Tensor& t : xs) record = record || internal::ShouldRecord({&t});
  if (record) {
    std::vector<ImplPtr> inputs;
    for (const Tensor& t : xs) inputs.push_back(t.impl());
    ImplPtr oi = out.impl();
    internal::Record(out, inputs, [inputs, offsets, oi, outer, out_row, a, after]() {
      const float* g = oi->grad;
      for (size_t k = 0; k < inputs.size(); ++k) {
        float* gx = internal::GradOf(inputs[k]);
        if (gx == nullptr) continue;
        const int64_t row = inputs[k]->shape.dim(a) * after;
        for (int64_t o = 0; o < outer; ++o) {
          const float* src = g + o * out_row + offsets[k];
          float* dst = gx + o * row;
          for (int64_t i = 0; i < row; ++i) dst[i] += src[i];
        }
      }
    });
  }
  return out;
}

Tensor Slice(const Tensor& x, int axis, int64_t start, int64_t length) {
  const int a = x.shape().NormalizeAxis(axis);
  WLA3_CHECK(start >= 0 && length >= 0 && start + length <= x.dim(a))
      << "Slice [" << start << ", " << start + length << ") of axis " << a << " of "
      << x.shape().ToString();
  Shape out_shape = x.shape();
  out_shape.set_dim(a, length);
  const int64_t outer = Prod(x.shape(), 0, a);
  const int64_t after = Prod(x.shape(), a + 1, x.rank());
  const int64_t in_row = x.dim(a) * after, out_row = length * after, off = start * after;
  Tensor out = internal::NewTensor(out_shape);
  for (int64_t o = 0; o < outer; ++o) {
    std::memcpy(out.data() + o * out_row, x.data() + o * in_row + off, size_t(out_row) * 4);
  }
  if (internal::ShouldRecord({&x})) {
    RecordGather(out, x, [=](int64_t i) { return (i / out_row) * in_row + off + i % out_row; });
  }
  return out;
}

Tensor IndexSelect(const Tensor& x, int axis, const std::vector<int64_t>& indices) {
  const int a = x.shape().NormalizeAxis(axis);
  for (int64_t idx : indices) {
    WLA3_CHECK(idx >= 0 && idx < x.dim(a))
        << "IndexSelect index " << idx << " out of range for axis " << a << " of "
        << x.shape().ToString();
  }
  Shape out_shape = x.shape();
  out_shape.set_dim(a, int64_t(indices.size()));
  const int64_t outer = Prod(x.shape(), 0, a);
  const int64_t after = Prod(x.shape(), a + 1, x.rank());
  const int64_t in_dim = x.dim(a), k = int64_t(indices.size());
  Tensor out = internal::NewTensor(out_shape);
  for (int64_t o = 0; o < outer; ++o) {
    for (int64_t j = 0; j < k; ++j) {
      std::memcpy(out.data() + (o * k + j) * after,
                  x.data() + (o * in_dim + indices[size_t(j)]) * after, size_t(after) * 4);
    }
  }
  if (internal::ShouldRecord({&x})) {
    // Repeated indices map several outputs to one input; RecordGather adds them in order.
    auto map = [indices, after, k, in_dim](int64_t i) {
      const int64_t inner = i % after;
      const int64_t j = (i / after) % k;
      const int64_t o = i / (after * k);
      return (o * in_dim + indices[size_t(j)]) * after + inner;
    };
    RecordGather(out, x, map);
  }
  return out;
}

Tensor Patchify(const Tensor& images, int patch) {
  WLA3_CHECK_EQ(images.rank(), 4) << "Patchify wants [B, C, H, W], got "
                                  << images.shape().ToString();
  const int64_t b = images.dim(0), c = images.dim(1), h = images.dim(2), w = images.dim(3);
  const int64_t p = patch;
  WLA3_CHECK(p > 0 && h % p == 0 && w % p == 0)
      << "Patchify: patch " << p << " does not divide " << images.shape().ToString();
  const int64_t hp = h / p, wp = w / p, vec = c * p * p;
  Tensor out = internal::NewTensor(Shape{b, hp * wp, vec});
  auto map = [=](int64_t o) {
    const int64_t v = o % vec;
    const int64_t patch_index = (o / vec) % (hp * wp);
    const int64_t bi = o / (vec * hp * wp);
    const int64_t ci = v / (p * p), dy = (v / p) % p, dx = v % p;
    const int64_t y = (patch_index / wp) * p + dy, xx = (patch_index % wp) * p + dx;
    return ((bi * c + ci) * h + y) * w + xx;
  };
  const float* px = images.data();
  float* po = out.data();
  const int64_t n = out.numel();
  for (int64_t o = 0; o < n; ++o) po[o] = px[map(o)];
  if (internal::ShouldRecord({&images})) RecordGather(out, images, map);
  return out;
}

Tensor Im2Col(const Tensor& x, int kernel, int stride, int pad) {
  WLA3_CHECK_EQ(x.rank(), 4) << "Im2Col wants [B, H, W, C], got " << x.shape().ToString();
  const int64_t b = x.dim(0), h = x.dim(1), w = x.dim(2), c = x.dim(3);
  const int64_t k = kernel, s = stride, p = pad;
  WLA3_CHECK(k >= 1 && s >= 1 && p >= 0 && p < k && h + 2 * p >= k && w + 2 * p >= k)
      << "Im2Col: kernel " << k << " stride " << s << " pad " << p << " on "
      << x.shape().ToString();
  const int64_t ho = (h + 2 * p - k) / s + 1, wo = (w + 2 * p - k) / s + 1, vec = k * k * c;
  Tensor out = internal::NewTensor(Shape{b, ho * wo, vec});
  // visit(row, f): for every kernel tap (dy, dx) of the windows in output row `row`
  // (= bi * ho + oy), f(column offset, input offset or -1 in the padding): each tap is
  // a run of c contiguous channels on both sides, channels-last.
  auto visit = [=](int64_t row, auto&& f) {
    const int64_t bi = row / ho, oy = row % ho;
    for (int64_t ox = 0; ox < wo; ++ox) {
      const int64_t col = (row * wo + ox) * vec;
      for (int64_t dy = 0; dy < k; ++dy) {
        const int64_t y = oy * s - p + dy;
        for (int64_t dx = 0; dx < k; ++dx) {
          const int64_t xx = ox * s - p + dx;
          const bool inside = y >= 0 && y < h && xx >= 0 && xx < w;
          f(col + (dy * k + dx) * c, inside ? ((bi * h + y) * w + xx) * c : int64_t{-1});
        }
      }
    }
  };
  const float* px = x.data();
  float* po = out.data();
  const int64_t row_grain = std::max<int64_t>(1, internal::kElementwiseGrain / (wo * vec));
  internal::ParallelFor(b * ho, row_grain, [&](int64_t first, int64_t end) {
    for (int64_t row = first; row < end; ++row) {
      visit(row, [&](int64_t o, int64_t i) {
        if (i < 0) {
          std::memset(po + o, 0, sizeof(float) * static_cast<size_t>(c));
        } else {
          std::memcpy(po + o, px + i, sizeof(float) * static_cast<size_t>(c));
        }
      });
    }
  });
  if (internal::ShouldRecord({&x})) {
    ImplPtr xi = x.impl(), oi = out.impl();
    // Overlapping windows read one input element many times and their gradients add up;
    // rows of one image overlap, images do not, so the scatter runs in parallel by image.
    const int64_t image_grain = std::max<int64_t>(1, row_grain / ho);
    internal::Record(out, {xi.get()}, [xi, oi, visit, b, ho, c, image_grain]() {
      float* gx = internal::GradOf(xi);
      const float* g = oi->grad;
      internal::ParallelFor(b, image_grain, [&](int64_t first, int64_t end) {
        for (int64_t row = first * ho; row < end * ho; ++row) {
          visit(row, [&](int64_t o, int64_t i) {
            if (i < 0) return;
            for (int64_t ci = 0; ci < c; ++ci) gx[i + ci] += g[o + ci];
          });
        }
      });
    });
  }
  return out;
}

}  // namespace wla3::tensor
