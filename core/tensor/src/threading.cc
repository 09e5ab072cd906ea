#include "wla3/tensor/threading.h"

#include <omp.h>

#include <Eigen/Core>

#include "wla3/common/check.h"

namespace wla3::tensor {

void SetNumThreads(int threads) {
  WLA3_CHECK_GE(threads, 1);
  omp_set_num_threads(threads);
  Eigen::setNbThreads(threads);
}

int NumThreads() { return omp_get_max_threads(); }

}  // namespace wla3::tensor
