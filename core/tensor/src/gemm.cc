#include "gemm.h"

#include <Eigen/Core>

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
}  // namespace

void Gemm(const float* a, int64_t a_rows, int64_t a_cols, int64_t lda, bool trans_a, const float* b,
          int64_t b_rows, int64_t b_cols, int64_t ldb, bool trans_b, float* c, int64_t ldc,
          bool accumulate) {
  const int64_t m = trans_a ? a_cols : a_rows;
  const int64_t k = trans_a ? a_rows : a_cols;
  const int64_t kb = trans_b ? b_cols : b_rows;
  const int64_t n = trans_b ? b_rows : b_cols;
  WLA3_CHECK_EQ(k, kb) << "GEMM inner dims";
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

}  // namespace wla3::tensor::internal
