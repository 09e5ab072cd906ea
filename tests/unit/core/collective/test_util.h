// Runs one function per rank on its own thread over an InprocHub.
#pragma once

#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "wla3/collective/communicator.h"
#include "wla3/collective/transport/inproc.h"

// Tests spell options with designated initializers and leave the rest at their
// defaults on purpose.
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"

namespace wla3::collective::testing {

inline constexpr uint64_t kJob = 0x77a1;

// fn(rank, comm) runs on one thread per member 0..world-1, generation 1.
inline void RunRanks(InprocHub& hub, int world, CommunicatorOptions options,
                     const std::function<void(int, Communicator&)>& fn) {
  std::vector<std::unique_ptr<Transport>> transports;
  for (int r = 0; r < world; ++r) transports.push_back(hub.Join(kJob, static_cast<uint16_t>(r)));
  std::vector<uint16_t> members;
  for (int r = 0; r < world; ++r) members.push_back(static_cast<uint16_t>(r));
  std::vector<std::thread> threads;
  for (int r = 0; r < world; ++r) {
    threads.emplace_back([&, r] {
      Communicator comm(transports[r].get(), options);
      Status s = comm.SetGeneration(1, members, Deadline::InMillis(1000));
      if (!s.ok()) std::abort();
      fn(r, comm);
    });
  }
  for (auto& t : threads) t.join();
}

// Values of mixed magnitude, so that a different summation order changes the bits.
inline std::vector<float> RankData(int rank, size_t n) {
  std::vector<float> v(n);
  uint64_t x = 0x9e3779b97f4a7c15ull * (rank + 1);
  for (size_t i = 0; i < n; ++i) {
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    const float u = static_cast<float>(x >> 40) / static_cast<float>(1 << 24);
    v[i] = (u - 0.5f) * ((i % 3 == 0) ? 1e4f : ((i % 3 == 1) ? 1.0f : 1e-3f));
  }
  return v;
}

}  // namespace wla3::collective::testing
