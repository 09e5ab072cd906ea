// Fast DDS transport for the collectives: one process per member.
//
// Two modes, chosen by the deployment (docs/collective.md has the measurements):
//   kSharedMemory  every member on one host. Chunks are the plain 1 MiB type
//                  wla3::collective::msg::Chunk moved by data-sharing: the sender fills
//                  a loaned slot of its shared-memory pool, readers sum from the slot in
//                  place. The overwrite hazard (a slot is acknowledged at take() and may
//                  be reused before the loan returns) is closed by extra_samples >= the
//                  readers' depth, and checked: Release() calls is_sample_valid() and
//                  fails with Internal if the slot was reused while held. The pool is
//                  mapped in each reader's process only while the writer exists (Fast DDS
//                  2.9 unmaps it when the writer goes, loans or not), so the destructor
//                  deletes its own readers first and keeps its chunk writers until every
//                  peer's reader of them is gone (bounded by linger_ms). A member killed
//                  outright cannot wait: a survivor that still holds one of its chunks
//                  when its participant lease expires faults; use the shared-memory
//                  transport (shm.h), which has no such window, where that matters.
//   kNetwork       members on different hosts (or network namespaces). Chunks are
//                  NetChunk (bounded sequence: only `count` floats on the wire) over
//                  UDPv4 with large socket buffers; no data-sharing. By default a chunk
//                  is one UDP datagram (kNetChunkFloats), which a lost datagram costs.
// Topics, per job (job hash in hex) and source member m:
//   wla3c/<job>/m<m>/all         broadcast stream, read by every peer
//   wla3c/<job>/m<m>/to/m<d>     direct stream to member d
//   wla3c/<job>/presence         heartbeats (Presence), liveliness lease = lease_ms
// QoS: reliable, keep-all, writer history `depth`, reader history 2*depth, transient-local
// (a reader that matches late still gets the chunks written before);
// a full writer history blocks Send (bounded by its deadline).
//
// Thread-safety: as Transport (transport.h). Owns its DDS entities (and the
// participant, unless one is passed in options).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wla3/collective/transport.h"
#include "wla3/common/status.h"

namespace eprosima::fastdds::dds {
class DomainParticipant;
}  // namespace eprosima::fastdds::dds

namespace wla3::collective {

enum class DdsMode { kSharedMemory, kNetwork };

// kNetwork's default chunk: 64 000 bytes, so that one chunk is one UDP datagram (<= 65 500
// bytes with the RTPS headers). With 1 MiB chunks (16 datagrams each) over 1 Gbit/s links
// 30-40% of the bytes on the wire were repairs and the ring reached 0.6-0.77 of the link
// rate; with these it reaches 0.97 (docs/benchmarks.md, "Across hosts").
inline constexpr size_t kNetChunkFloats = 16000;

struct DdsTransportOptions {
  // DDS domain. REQUIRES: 0 <= domain <= 232. Default: 0.
  int domain = 0;
  // Hash64 of the job id (every chunk and topic carries it). REQUIRED.
  uint64_t job = 0;
  // This process's member id. REQUIRES: < kMaxMembers.
  uint16_t member = 0;
  DdsMode mode = DdsMode::kSharedMemory;
  // Writer history per stream, in chunks. Default: 8. REQUIRES: 2 <= depth <= 64.
  int depth = 8;
  // Floats per chunk. 0: the mode's default, kMaxChunkFloats for kSharedMemory (a chunk
  // costs one copy and one reader wake-up whatever its size) and kNetChunkFloats for
  // kNetwork. Default: 0. REQUIRES: chunk_floats <= kMaxChunkFloats.
  size_t chunk_floats = 0;
  // kNetwork: the IPv4 addresses to use (whitelist); empty: every interface.
  // kSharedMemory always uses 127.0.0.1 for discovery.
  std::vector<std::string> interfaces;
  // Participant liveliness lease (how soon a dead peer's readers stop holding up
  // writers). Unit: ms. Default: 1000. REQUIRES: >= 200.
  int64_t participant_lease_ms = 1000;
  // Presence writer liveliness lease. Unit: ms. Default: 1500.
  int64_t lease_ms = 1500;
  // Longest the destructor waits for peers before deleting the chunk writers. kNetwork:
  // until every chunk is acknowledged. kSharedMemory: until every peer's reader of this
  // member's streams is deleted, because a peer may still be reading a loaned chunk after
  // acknowledging it (see the header comment). Unit: ms. Default: 2000. REQUIRES: >= 0.
  int64_t linger_ms = 2000;
  // DDS Security (the secure profile, dds/security.h): the bundle folder and this
  // member's identity in it, for the participant the transport creates. Both empty:
  // unsecured. Ignored when `participant` is given (it has its own).
  std::string security_dir;
  std::string identity;
  // An existing participant to create the entities in (for instance
  // wla3::dds::Participant::raw()); not owned. Null: create one from the options above.
  eprosima::fastdds::dds::DomainParticipant* participant = nullptr;

  Status Validate() const;
};

// Creates the transport and its presence and broadcast endpoints. Streams to peers are
// created by Connect. Errors: InvalidArgument, Unavailable (Fast DDS refused an entity).
Expected<std::unique_ptr<Transport>> CreateDdsTransport(const DdsTransportOptions& options);

}  // namespace wla3::collective
