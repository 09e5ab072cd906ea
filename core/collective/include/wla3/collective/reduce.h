// Reduce (sum) of a float vector to one root rank: for small vectors such as mask
// counts and loss numerators when only one rank needs the total. Every rank sends its
// vector to the root on its direct stream; the root sums in rank order.
// Same calling rules and errors as Allreduce (allreduce.h). Nothing allocated per call.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "wla3/collective/communicator.h"

namespace wla3::collective {

class Reduce {
 public:
  explicit Reduce(Communicator* comm);
  // On the root, data[0..n) becomes the sum over ranks; elsewhere it is unchanged.
  Status Run(int root, float* data, size_t n, uint64_t step);

 private:
  Communicator* comm_;
  std::vector<Received> held_;
  std::vector<const float*> sources_;
};

}  // namespace wla3::collective
