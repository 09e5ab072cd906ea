#include "wla3/collective/broadcast.h"

#include <algorithm>
#include <cstring>

#include "internal.h"
#include "wla3/common/check.h"

namespace wla3::collective {

Broadcast::Broadcast(Communicator* comm) : comm_(comm) { WLA3_CHECK(comm_ != nullptr); }

Status Broadcast::Run(int root, float* data, size_t n, uint64_t step) {
  const uint32_t op = comm_->NextOp();
  const int world = comm_->world();
  WLA3_CHECK(root >= 0 && root < world) << "broadcast root " << root;
  if (world == 1 || n == 0) return Status::Ok();
  Transport* t = comm_->transport();
  const size_t chunk = t->max_chunk_floats();
  const uint16_t root_member = comm_->member(root);
  for (size_t off = 0; off < n; off += chunk) {
    ChunkHeader h = MakeHeader(
        *comm_, ChunkKind::kBroadcast, step, op, 0, static_cast<uint32_t>(off),
        static_cast<uint32_t>(std::min(chunk, n - off)), static_cast<uint32_t>(n), kAllMembers);
    if (comm_->rank() == root) {
      // A full stream blocks until every peer has read; the bound still applies.
      WLA3_RETURN_IF_ERROR(comm_->SendBounded(Channel::kBroadcast, h, data + off));
      continue;
    }
    Received got;
    int64_t waited = 0;
    Status s = comm_->ReceiveBounded(root_member, Channel::kBroadcast, &got, &waited);
    if (s.code() == Code::kTimeout) {
      StallReport report;
      report.what = "broadcast";
      report.generation = comm_->generation();
      report.step = step;
      report.op = op;
      report.offset = h.offset;
      report.missing_ranks.push_back(root);
      report.missing_members.push_back(root_member);
      return comm_->Stall(std::move(report), waited);
    }
    WLA3_RETURN_IF_ERROR(s);
    h.src = got.header.src;
    Status match = internal::CheckChunk("broadcast", got.header, h);
    if (match.ok()) std::memcpy(data + off, got.data, h.count * sizeof(float));
    Status released = t->Release(&got);
    WLA3_RETURN_IF_ERROR(match);
    WLA3_RETURN_IF_ERROR(released);
  }
  return Status::Ok();
}

}  // namespace wla3::collective
