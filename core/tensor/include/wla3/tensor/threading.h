// Intra-op parallelism. Large GEMMs (Eigen) and the element-wise, normalisation and
// attention kernels split work over an OpenMP team of NumThreads() threads.
//
// Thread-safety: SetNumThreads is process-wide; call it at start-up (it is the
// `threads` option of training stages), not while ops run on other threads.
#pragma once

namespace wla3::tensor {

// REQUIRES: threads >= 1. Default: the OpenMP default (the number of cores, or
// OMP_NUM_THREADS when set).
void SetNumThreads(int threads);
int NumThreads();

}  // namespace wla3::tensor
