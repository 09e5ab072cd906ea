// Broadcast of a float buffer from one root rank to every rank: state sync to members
// that join a generation (parameters, optimizer moments, EMA normalisers, step).
// The root publishes on its broadcast stream; every other rank copies what it reads.
// Same calling rules and errors as Allreduce (allreduce.h). Nothing allocated per call.
#pragma once

#include <cstddef>
#include <cstdint>

#include "wla3/collective/communicator.h"

namespace wla3::collective {

class Broadcast {
 public:
  explicit Broadcast(Communicator* comm);
  // data[0..n) on every rank becomes the root's.
  Status Run(int root, float* data, size_t n, uint64_t step);

 private:
  Communicator* comm_;
};

}  // namespace wla3::collective
