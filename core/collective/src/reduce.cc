#include "wla3/collective/reduce.h"

#include <algorithm>

#include "internal.h"
#include "wla3/collective/allreduce.h"
#include "wla3/common/check.h"

namespace wla3::collective {

Reduce::Reduce(Communicator* comm) : comm_(comm), held_(kMaxMembers), sources_(kMaxMembers) {
  WLA3_CHECK(comm_ != nullptr);
}

Status Reduce::Run(int root, float* data, size_t n, uint64_t step) {
  const uint32_t op = comm_->NextOp();
  const int world = comm_->world();
  WLA3_CHECK(root >= 0 && root < world) << "reduce root " << root;
  if (world == 1 || n == 0) return Status::Ok();
  Transport* t = comm_->transport();
  const int me = comm_->rank();
  const size_t chunk = t->max_chunk_floats();
  for (size_t off = 0; off < n; off += chunk) {
    ChunkHeader h = MakeHeader(*comm_, ChunkKind::kReduce, step, op, 0, static_cast<uint32_t>(off),
                               static_cast<uint32_t>(std::min(chunk, n - off)),
                               static_cast<uint32_t>(n), comm_->member(root));
    if (me != root) {
      WLA3_RETURN_IF_ERROR(comm_->SendBounded(Channel::kDirect, h, data + off));
      continue;
    }
    Status failed;
    for (int r = 0; r < world && failed.ok(); ++r) {
      held_[r].slot = -1;
      if (r == me) {
        sources_[r] = data + off;
        continue;
      }
      int64_t waited = 0;
      Status s = comm_->ReceiveBounded(comm_->member(r), Channel::kDirect, &held_[r], &waited);
      if (s.code() == Code::kTimeout) {
        StallReport report;
        report.what = "reduce";
        report.generation = comm_->generation();
        report.step = step;
        report.op = op;
        report.offset = h.offset;
        report.missing_ranks.push_back(r);
        report.missing_members.push_back(comm_->member(r));
        failed = comm_->Stall(std::move(report), waited);
        break;
      }
      if (!s.ok()) {
        failed = s;
        break;
      }
      h.src = held_[r].header.src;
      failed = internal::CheckChunk("reduce", held_[r].header, h);
      sources_[r] = held_[r].data;
    }
    if (failed.ok()) SumInOrder(sources_.data(), world, data + off, h.count);
    for (int r = 0; r < world; ++r) {
      if (r == me || held_[r].slot < 0) continue;
      Status s = t->Release(&held_[r]);
      if (failed.ok()) failed = s;
    }
    WLA3_RETURN_IF_ERROR(failed);
  }
  return Status::Ok();
}

}  // namespace wla3::collective
