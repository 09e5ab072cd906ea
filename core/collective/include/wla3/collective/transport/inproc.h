// In-process transport: members are threads of one process that share an InprocHub.
// For testing the algorithms and the membership logic without discovery, and for
// injecting faults (a member killed mid-operation, a member that stays silent).
//
//   InprocHub hub;
//   std::unique_ptr<Transport> t0 = hub.Join(job, /*member=*/0);
//   std::unique_ptr<Transport> t1 = hub.Join(job, /*member=*/1);
//   // one thread per member drives a Communicator over its transport
//
// Thread-safety: every method of the hub and of its transports is thread-safe. The hub
// must outlive the transports it made. Streams are allocated at Connect, not per chunk.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "wla3/collective/transport.h"

namespace wla3::collective {

struct InprocOptions {
  // Floats per chunk. Small values exercise chunking in tests. Default: kMaxChunkFloats.
  // REQUIRES: 1 <= chunk_floats <= kMaxChunkFloats.
  size_t chunk_floats = kMaxChunkFloats;
  // Chunks in flight per stream before Send blocks. Default: 8. REQUIRES: >= 2.
  int depth = 8;
  // Whether transports report shared_memory() (selects publish-all under kAuto).
  bool shared_memory = true;
};

class InprocHub {
 public:
  explicit InprocHub(InprocOptions options = {});
  ~InprocHub();
  InprocHub(const InprocHub&) = delete;
  InprocHub& operator=(const InprocHub&) = delete;

  // A transport for `member` of `job`. REQUIRES: member < kMaxMembers, not joined yet.
  std::unique_ptr<Transport> Join(uint64_t job, uint16_t member);

  // Fault injection. After Kill, the member's sends and heartbeats vanish and its
  // receives fail with Cancelled, as if the process had died.
  void Kill(uint16_t member);

  struct State;

 private:
  std::shared_ptr<State> state_;
};

}  // namespace wla3::collective
