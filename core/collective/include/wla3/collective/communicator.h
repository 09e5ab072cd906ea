// One generation of one job's collective group: which members take part, in which
// rank order, and the bounded waits that every collective obeys.
//
//   InprocHub hub;                                   // or a DdsTransport per process
//   auto transport = hub.Join(job_hash, member);
//   Communicator comm(transport.get(), {});
//   WLA3_RETURN_IF_ERROR(comm.SetGeneration(1, {0, 1, 2}, Deadline::InMillis(5000)));
//   Allreduce allreduce(&comm, {});
//   WLA3_RETURN_IF_ERROR(allreduce.Run(grads, n, step));
//
// Rank r is the r-th smallest member id of the generation; every sum is taken in rank
// order, so every rank computes bitwise-identical results (DESIGN.md §5).
//
// Thread-safety: not thread-safe; one thread drives a Communicator and its algorithms.
// It does not own the Transport, which must outlive it.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "wla3/collective/transport.h"
#include "wla3/common/status.h"

namespace wla3::collective {

struct CommunicatorOptions {
  // Bound on every wait inside one collective call (a peer's chunk, a full stream).
  // A call that runs out fails with Timeout and a stall report. Unit: ms.
  // Default: 10000. REQUIRES: > 0.
  int64_t timeout_ms = 10000;
  // Chunks a rank sends ahead of what it has received, per stream. Clamped below the
  // transport's stream depth. Default: 8. REQUIRES: >= 1.
  int window = 8;
  // Asked between slices of every wait (every poll_ms): a non-OK Status ends the wait
  // with that Status. The training loop passes Membership::CheckView here so that a
  // lost peer ends a collective within its lease rather than after timeout_ms.
  // Default: none.
  std::function<Status()> abort_check;
  // Unit: ms. Default: 50. REQUIRES: > 0.
  int64_t poll_ms = 50;

  Status Validate() const;
};

// What a collective was waiting for when its bounded wait ran out.
struct StallReport {
  const char* what = "";  // "allreduce", "reduce", "broadcast"
  uint32_t generation = 0;
  uint64_t step = 0;
  uint32_t op = 0;
  uint32_t bucket = 0;
  uint32_t offset = 0;  // float offset within the bucket of the chunk awaited
  std::vector<int> missing_ranks;
  std::vector<uint16_t> missing_members;
  // "allreduce gen 3 step 17 op 2: waited 10000 ms for ranks [2] (members [5]) at
  //  bucket 4 offset 262144"
  std::string ToString(int64_t waited_ms) const;
};

class Communicator {
 public:
  Communicator(Transport* transport, CommunicatorOptions options);

  // Starts generation `generation` with `members` (any order; must contain this
  // member, no duplicates, ids < kMaxMembers). Resets the operation counter and
  // connects the transport's streams. Errors: InvalidArgument, Timeout.
  Status SetGeneration(uint32_t generation, std::vector<uint16_t> members,
                       Deadline connect_deadline);

  Transport* transport() const { return transport_; }
  const CommunicatorOptions& options() const { return options_; }
  uint32_t generation() const { return generation_; }
  int rank() const { return rank_; }
  int world() const { return static_cast<int>(members_.size()); }
  uint16_t member(int rank) const { return members_[rank]; }
  const std::vector<uint16_t>& members() const { return members_; }
  // Bitmask of the generation's member ids.
  uint64_t view() const { return view_; }
  // Chunks a rank may have outstanding per stream (window clamped to the transport).
  int window() const;

  // Sequence number of the next collective call; every rank calls collectives in the
  // same order, so equal numbers name the same call.
  uint32_t NextOp() { return next_op_++; }

  // Transport::Receive / Send bounded by timeout_ms, in slices of poll_ms with
  // abort_check asked between slices. *waited_ms is how long the call waited.
  Status ReceiveBounded(uint16_t src, Channel channel, Received* out, int64_t* waited_ms);
  Status SendBounded(Channel channel, const ChunkHeader& header, const float* data);

  // Records the stall of the last call that timed out and returns its Status.
  Status Stall(StallReport report, int64_t waited_ms);
  const StallReport& last_stall() const { return last_stall_; }

 private:
  Transport* transport_;
  CommunicatorOptions options_;
  uint32_t generation_ = 0;
  int rank_ = -1;
  std::vector<uint16_t> members_;
  uint64_t view_ = 0;
  uint32_t next_op_ = 0;
  StallReport last_stall_;
};

// A header for a chunk of the current generation (src filled in by the transport).
ChunkHeader MakeHeader(const Communicator& comm, ChunkKind kind, uint64_t step, uint32_t op,
                       uint32_t bucket, uint32_t offset, uint32_t count, uint32_t bucket_floats,
                       uint16_t dst);

}  // namespace wla3::collective
