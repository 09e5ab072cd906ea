// Shared-memory transport for members on one host: chunk streams are rings in POSIX
// shared memory, heartbeats and presence go over DDS (a DdsTransport it owns).
//
// Why next to DdsMode::kSharedMemory: Fast DDS data-sharing moves the same plain chunks
// with one copy, but every sample costs a wake-up of the reader's delivery thread
// (~100 us here), which caps small allreduces at ~10 k/s and large ones at ~2.5 GB/s
// (docs/collective.md, docs/benchmarks.md). These rings are read by polling, so a
// chunk is visible to its reader within a microsecond (spin, then yield, then sleep).
//
// Layout: one segment per stream, /dev/shm/wla3c.<domain>.<job>.m<src>.all (read by every
// peer) and ....m<src>.to.m<dst>; each holds `depth` slots of (ChunkHeader, floats), a
// write sequence and one read cursor per member. The writer reuses a slot only after
// every reader of the generation has released it, so there is no overwrite hazard.
// Segments are touched when created (no page faults later) and unlinked by their writer
// on destruction. A killed writer's segments are removed by the next writer of the same
// name, or by RemoveDeadShmRings, which the first transport of every process runs: the
// rings are RAM (4 MiB each by default), and jobs rarely run again under the same id.
//
// Thread-safety: as Transport (transport.h).
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "wla3/collective/transport.h"
#include "wla3/collective/transport/dds.h"

namespace wla3::collective {

struct ShmTransportOptions {
  // Domain, job and member (shared with the presence DdsTransport). Only `domain`,
  // `job`, `member`, `participant_lease_ms`, `lease_ms` and `participant` are used.
  DdsTransportOptions dds;
  // Slots per stream. Default: 16. REQUIRES: 2 <= depth <= 1024.
  int depth = 16;
  // Floats per slot. Default: 65536 (256 KiB). REQUIRES: 1 <= chunk_floats <=
  // kMaxChunkFloats.
  size_t chunk_floats = 65536;
  // How long a wait spins before it yields (and, after 10 ms, sleeps). Spinning covers
  // a peer on another core; yielding lets a peer that shares this core run. Bind ranks
  // to distinct cores (as mpirun does) for the best latency. Unit: us. Default: 50.
  int64_t spin_us = 50;

  Status Validate() const;
};

// Errors: InvalidArgument, IoError (shm_open/mmap), Unavailable (DDS).
Expected<std::unique_ptr<Transport>> CreateShmTransport(const ShmTransportOptions& options);

struct ShmRingCleanup {
  int rings_removed = 0;
  uint64_t bytes_freed = 0;  // allocated bytes of the removed rings
};

// Removes the rings ("wla3c.*" in `dir`) whose writer is dead. A writer holds an
// exclusive flock(2) on its ring for as long as it lives, and the kernel drops it when
// the process dies, however it dies; a ring is removed only when that lock can be taken
// AND the ring is at least `min_age` old (the window between a writer creating the file
// and locking it). A reader that still maps a removed ring keeps its mapping. Files it
// cannot open are left alone. Never blocks.
ShmRingCleanup RemoveDeadShmRings(const std::string& dir = "/dev/shm",
                                  std::chrono::seconds min_age = std::chrono::seconds(10));

}  // namespace wla3::collective
