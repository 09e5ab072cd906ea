// The narrow interface every collective algorithm talks to, and the messages it moves.
//
// A Transport moves bounded chunks of floats between the members of one job. Members
// are processes (or threads, in tests) with a stable 16-bit id for the life of the job;
// ranks are positions of members in one generation (communicator.h) and only the
// algorithms know them. Two channels leave every member:
//   kBroadcast  one stream read by every peer (on one host: one copy in shared memory)
//   kDirect     one stream per destination peer (between hosts: no wasted bandwidth)
// Each (source, channel) stream is FIFO: Receive() returns chunks in the order the
// source sent them, which is the order every deterministic algorithm consumes them.
//
// Implementations: InprocTransport (transport/inproc.h, ranks as threads, fault
// injection for tests), ShmTransport (transport/shm.h, POSIX shared memory between the
// processes of one host) and DdsTransport (transport/dds.h, Fast DDS data-sharing on one
// host, UDP between hosts).
//
// Thread-safety: one thread drives the collectives of a Transport (Send, Receive,
// Release, Connect); PublishPresence and ReadPresences may be called from any thread.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "wla3/common/clock.h"
#include "wla3/common/status.h"

namespace wla3::collective {

// Destination of a broadcast chunk.
inline constexpr uint16_t kAllMembers = 0xffff;
// Largest member id + 1 (membership views are 64-bit masks).
inline constexpr int kMaxMembers = 64;
// Floats in one chunk (the IDL's fixed array: 1 MiB).
inline constexpr size_t kMaxChunkFloats = 262144;

enum class Channel : uint8_t { kBroadcast = 0, kDirect = 1 };

// Which phase of which algorithm wrote a chunk; a receiver checks it so that a
// mismatch between ranks' call sequences is an error, not silent corruption.
enum class ChunkKind : uint32_t {
  kPublish = 1,        // allreduce, publish-and-read-all
  kReduceScatter = 2,  // allreduce, ring phase 1
  kAllgather = 3,      // allreduce, ring phase 2
  kReduce = 4,
  kBroadcast = 5,
};

// Every chunk carries job, generation, step, operation and bucket (DESIGN.md §3).
struct ChunkHeader {
  uint64_t job = 0;         // Hash64 of the job id
  uint32_t generation = 0;  // membership epoch
  uint64_t step = 0;        // training step (caller's sequence)
  uint32_t op = 0;          // collective sequence number within the generation
  uint32_t bucket = 0;      // bucket index within the operation
  uint16_t src = 0;         // sending member
  uint16_t dst = kAllMembers;
  ChunkKind kind = ChunkKind::kPublish;
  uint32_t offset = 0;         // first float of this slice within the bucket
  uint32_t count = 0;          // floats in this slice, <= kMaxChunkFloats
  uint32_t bucket_floats = 0;  // floats in the whole bucket
};

// A received chunk. `data` points at `header.count` floats owned by the transport
// (on one host: the sender's shared-memory slot) and stays valid until Release().
struct Received {
  ChunkHeader header;
  const float* data = nullptr;
  // Transport-private handle of the loan.
  int slot = -1;
  uint16_t src = 0;
  Channel channel = Channel::kBroadcast;
};

enum class PresenceState : uint32_t {
  kJoining = 1,    // wants to be admitted at the next generation
  kProposing = 2,  // agreeing on a new generation (view = proposed members)
  kActive = 3,     // training in `generation` (view = its members)
  kLeaving = 4,    // finished or failed; drop it from the next generation
};

// One member's heartbeat, as last published.
struct Presence {
  uint16_t member = 0;
  PresenceState state = PresenceState::kJoining;
  uint32_t generation = 0;
  uint64_t view = 0;  // bitmask of member ids
  uint64_t committed_step = 0;
  uint64_t host = 0;
  uint64_t seq = 0;
  // Filled by ReadPresences: how long ago this member was last heard. Unit: ms.
  int64_t age_ms = 0;
};

struct TransportStats {
  uint64_t chunks_sent = 0;
  uint64_t chunks_received = 0;
  uint64_t bytes_sent = 0;
  uint64_t bytes_received = 0;
  // Chunks of an older generation or another job, dropped unread.
  uint64_t stale_dropped = 0;
  // Loaned samples found overwritten after use (data-sharing hazard). Must stay 0.
  uint64_t overwritten = 0;
};

class Transport {
 public:
  virtual ~Transport() = default;

  virtual uint16_t member() const = 0;
  virtual uint64_t job() const = 0;
  // Floats per chunk, <= kMaxChunkFloats.
  virtual size_t max_chunk_floats() const = 0;
  // Chunks a source may have in flight per stream before Send blocks; algorithms keep
  // their send window below it so that every rank can always make progress.
  virtual int stream_depth() const = 0;
  // True when every peer shares memory with this member, so that a broadcast costs one
  // copy (publish-and-read-all is then the fast algorithm).
  virtual bool shared_memory() const = 0;

  // Opens the streams to and from `peers` (member ids, without this member) and waits
  // until they are matched. Streams to members not listed may be closed. Allocates.
  // Errors: Timeout naming the peers that did not appear.
  virtual Status Connect(const std::vector<uint16_t>& peers, Deadline deadline) = 0;

  // Sends header.count floats from `data`; header.src is set to member(). Blocks while
  // the stream is full, up to `deadline` (Timeout). kDirect requires header.dst.
  virtual Status Send(Channel channel, const ChunkHeader& header, const float* data,
                      Deadline deadline) = 0;

  // The next chunk from `src` on `channel` whose job is job() and whose generation is
  // >= min_generation; older ones are dropped and counted in stats().stale_dropped.
  // At most one chunk per (src, channel) may be held; Release it before the next.
  // Errors: Timeout when nothing arrived by `deadline`.
  virtual Status Receive(uint16_t src, Channel channel, uint32_t min_generation, Deadline deadline,
                         Received* out) = 0;
  // Returns the chunk's storage. Error Internal if the sender overwrote the data while
  // it was held (the caller's result is then wrong and must be discarded).
  virtual Status Release(Received* received) = 0;

  // Heartbeats: publish this member's state (the transport stamps member and host).
  virtual Status PublishPresence(const Presence& presence) = 0;
  // The latest presence of every member heard from (this one included), with age_ms.
  // Reuses `out`'s capacity.
  virtual void ReadPresences(std::vector<Presence>* out) = 0;
  // Hash of this host's name (equal hosts: shared memory possible).
  virtual uint64_t host() const = 0;

  virtual TransportStats stats() const = 0;
};

}  // namespace wla3::collective
