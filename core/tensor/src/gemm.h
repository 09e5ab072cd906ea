// Row-major GEMM on raw pointers over Eigen (the only place that spells out Eigen's
// matrix products, so every op shares one set of instantiations).
#pragma once

#include <cstdint>

namespace wla3::tensor::internal {

// C (m x n) = op(A) op(B), or C += op(A) op(B) when accumulate. A is stored row-major
// as a_rows x a_cols with row stride lda (>= a_cols); op(A) = A^T when trans_a. The
// same holds for B and C (row stride ldc). Eigen splits large products over the
// OpenMP team; inside a parallel region it runs on the calling thread.
void Gemm(const float* a, int64_t a_rows, int64_t a_cols, int64_t lda, bool trans_a, const float* b,
          int64_t b_rows, int64_t b_cols, int64_t ldb, bool trans_b, float* c, int64_t ldc,
          bool accumulate);

// Contiguous shorthand (lda = a_cols, ldb = b_cols, ldc = n).
inline void Gemm(const float* a, int64_t a_rows, int64_t a_cols, bool trans_a, const float* b,
                 int64_t b_rows, int64_t b_cols, bool trans_b, float* c, bool accumulate) {
  const int64_t n = trans_b ? b_rows : b_cols;
  Gemm(a, a_rows, a_cols, a_cols, trans_a, b, b_rows, b_cols, b_cols, trans_b, c, n, accumulate);
}

}  // namespace wla3::tensor::internal
