// The implementation side of tensor.h that the op implementations share (not part of
// the public API): pooled storage, recording backward rules on the tape, gradient
// buffers, threading and broadcasting helpers. Implemented in tensor.cc.
#pragma once

#include <omp.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <utility>
#include <vector>

#include "wla3/common/check.h"
#include "wla3/tensor/tensor.h"

namespace wla3::tensor::internal {

using ImplPtr = std::shared_ptr<TensorImpl>;

// Pooled float storage: a buffer of exactly `n` floats, 64-byte aligned, returned to a
// process-wide pool when the last owner lets go (so steady-state training steps do no
// page-faulting allocations).
std::shared_ptr<float> AllocateFloats(size_t n);

// A new output tensor with uninitialised pooled data and no gradient.
Tensor NewTensor(const Shape& shape);

// True when an op on these inputs must record its backward rule.
inline bool ShouldRecord(std::initializer_list<const Tensor*> inputs) {
  if (Tape::Current() == nullptr || NoGradGuard::Active()) return false;
  for (const Tensor* t : inputs) {
    if (t != nullptr && t->defined() && t->requires_grad()) return true;
  }
  return false;
}

// Marks `out` as requiring grad and pushes `backward` onto the current tape. The
// closure captures what it needs (input impls, saved tensors) by value. `inputs` names
// every tensor whose gradient `backward` may write (null entries are skipped; naming
// one twice is harmless): a LeafWatch reports a leaf's gradient final after the rule
// of the earliest op naming it, so a rule that writes an input it did not name would
// change a gradient that a caller may already be sending (leaf_watch.h).
void Record(Tensor& out, std::initializer_list<const TensorImpl*> inputs,
            std::function<void()> backward);
void Record(Tensor& out, const std::vector<ImplPtr>& inputs, std::function<void()> backward);

// The gradient buffer of `t`, allocated and zeroed on first use. Null when t does not
// require a gradient (callers then skip that input).
float* GradOf(const ImplPtr& t);
inline float* GradOf(const Tensor& t) {
  return t.defined() && t.requires_grad() ? GradOf(t.impl()) : nullptr;
}

// Runs fn(begin, end) over [0, n) in chunks on the OpenMP team when n is large enough
// that threading pays (grain: the smallest chunk worth a thread). Chunks are handed
// out dynamically, a few per thread, so that a thread descheduled by another process
// on a shared machine delays only its current chunk, not the whole op.
template <typename Fn>
void ParallelFor(int64_t n, int64_t grain, Fn&& fn) {
  const int threads = omp_in_parallel() ? 1 : omp_get_max_threads();
  if (threads <= 1 || n <= grain) {
    if (n > 0) fn(int64_t{0}, n);
    return;
  }
  const int64_t chunks = std::min<int64_t>(4 * int64_t(threads), (n + grain - 1) / grain);
  const int team = static_cast<int>(std::min<int64_t>(threads, chunks));
#pragma omp parallel for num_threads(team) schedule(dynamic, 1)
  for (int64_t c = 0; c < chunks; ++c) {
    const int64_t begin = n * c / chunks;
    const int64_t end = n * (c + 1) / chunks;
    fn(begin, end);
  }
}

// Element-wise kernels above this many elements are split over threads.
inline constexpr int64_t kElementwiseGrain = 1 << 15;

// Shapes padded to rank 4 (leading 1s) with the strides of an operand inside an output
// shape: stride 0 on broadcast dims.
struct Strided4 {
  std::array<int64_t, 4> dims{1, 1, 1, 1};
  std::array<int64_t, 4> strides{0, 0, 0, 0};
};
std::array<int64_t, 4> Pad4(const Shape& s);
// Strides of `operand` when iterated in the padded index space of `out`.
Strided4 BroadcastStrides(const Shape& operand, const Shape& out);

}  // namespace wla3::tensor::internal
