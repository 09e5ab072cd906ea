#include "gemm.h"

#include <omp.h>

#include <Eigen/Core>
#include <algorithm>

#include "wla3/common/check.h"

namespace wla3::tensor::internal {
namespace {
using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Stride = Eigen::OuterStride<>;
using CMap = Eigen::Map<const RowMat, Eigen::Unaligned, Stride>;
using MMap = Eigen::Map<RowMat, Eigen::Unaligned, Stride>;

template <typename L, typename R>
void Store(MMap& c, const L& l, const R& r, bool accumulate) {
  if (accumulate) {
    c.noalias() += l * r;
  } else {
    c.noalias() = l * r;
  }
}

// One Eigen product on the calling thread.
void GemmSequential(const float* a, int64_t a_rows, int64_t a_cols, int64_t lda, bool trans_a,
                    const float* b, int64_t b_rows, int64_t b_cols, int64_t ldb, bool trans_b,
                    float* c, int64_t ldc, bool accumulate) {
  const int64_t m = trans_a ? a_cols : a_rows;
  const int64_t k = trans_a ? a_rows : a_cols;
  const int64_t n = trans_b ? b_rows : b_cols;
  CMap A(a, a_rows, a_cols, Stride(lda));
  CMap B(b, b_rows, b_cols, Stride(ldb));
  MMap C(c, m, n, Stride(ldc));
  if (m == 0 || n == 0) return;
  if (k == 0) {
    if (!accumulate) C.setZero();
    return;
  }
  if (!trans_a && !trans_b) {
    Store(C, A, B, accumulate);
  } else if (!trans_a && trans_b) {
    Store(C, A, B.transpose(), accumulate);
  } else if (trans_a && !trans_b) {
    Store(C, A.transpose(), B, accumulate);
  } else {
    Store(C, A.transpose(), B.transpose(), accumulate);
  }
}
}  // namespace

// Large products are split into independent blocks of C, one per thread, each an
// Eigen product on the calling thread. Eigen's own threaded GEMM synchronises its
// threads by busy-waiting inside every product, which on a machine shared with other
// processes costs more than it gains; independent blocks need one barrier at the end.
// Each element of C is computed by the same kernel in the same order whatever the
// thread count, so results do not depend on it.
void Gemm(const float* a, int64_t a_rows, int64_t a_cols, int64_t lda, bool trans_a, const float* b,
          int64_t b_rows, int64_t b_cols, int64_t ldb, bool trans_b, float* c, int64_t ldc,
          bool accumulate) {
  const int64_t m = trans_a ? a_cols : a_rows;
  const int64_t k = trans_a ? a_rows : a_cols;
  const int64_t kb = trans_b ? b_cols : b_rows;
  const int64_t n = trans_b ? b_rows : b_cols;
  WLA3_CHECK_EQ(k, kb) << "GEMM inner dims";
  const int threads = omp_in_parallel() ? 1 : omp_get_max_threads();
  if (threads <= 1 || 2.0 * double(m) * double(n) * double(k) < 4e6) {
    GemmSequential(a, a_rows, a_cols, lda, trans_a, b, b_rows, b_cols, ldb, trans_b, c, ldc,
                   accumulate);
    return;
  }
  // Split the longer side of C, at multiples of 16 (whole SIMD registers). Products
  // with a long inner dim (weight gradients) get one block per thread, since every
  // block re-packs the whole other operand; the rest get a few blocks per thread,
  // handed out dynamically (see ParallelFor).
  const bool split_rows = m >= n;
  const int64_t extent = split_rows ? m : n;
  const bool reduction_heavy = k >= 4 * std::max(m, n);
  const int64_t per_thread = reduction_heavy ? 1 : 4;
  const int64_t parts = std::min<int64_t>(per_thread * threads, std::max<int64_t>(1, extent / 32));
  const int team = static_cast<int>(std::min<int64_t>(threads, parts));
#pragma omp parallel for num_threads(team) schedule(dynamic, 1)
  for (int64_t t = 0; t < parts; ++t) {
    const int64_t begin = (extent * t / parts) / 16 * 16;
    const int64_t end = t + 1 == parts ? extent : (extent * (t + 1) / parts) / 16 * 16;
    if (end <= begin) continue;
    if (split_rows) {
      // Rows [begin, end) of op(A) and of C.
      const float* as = trans_a ? a + begin : a + begin * lda;
      GemmSequential(as, trans_a ? a_rows : end - begin, trans_a ? end - begin : a_cols, lda,
                     trans_a, b, b_rows, b_cols, ldb, trans_b, c + begin * ldc, ldc, accumulate);
    } else {
      // Columns [begin, end) of op(B) and of C.
      const float* bs = trans_b ? b + begin * ldb : b + begin;
      GemmSequential(a, a_rows, a_cols, lda, trans_a, bs, trans_b ? end - begin : b_rows,
                     trans_b ? b_cols : end - begin, ldb, trans_b, c + begin, ldc, accumulate);
    }
  }
}

}  // namespace wla3::tensor::internal
