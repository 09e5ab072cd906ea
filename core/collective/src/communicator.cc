#include "wla3/collective/communicator.h"

#include <algorithm>
#include <sstream>

#include "wla3/common/check.h"

namespace wla3::collective {

Status CommunicatorOptions::Validate() const {
  if (timeout_ms <= 0) {
    return Status::InvalidArgument("CommunicatorOptions::timeout_ms must be > 0, got " +
                                   std::to_string(timeout_ms));
  }
  if (window < 1) {
    return Status::InvalidArgument("CommunicatorOptions::window must be >= 1, got " +
                                   std::to_string(window));
  }
  if (poll_ms <= 0) {
    return Status::InvalidArgument("CommunicatorOptions::poll_ms must be > 0, got " +
                                   std::to_string(poll_ms));
  }
  return Status::Ok();
}

std::string StallReport::ToString(int64_t waited_ms) const {
  std::ostringstream out;
  out << what << " gen " << generation << " step " << step << " op " << op << ": waited "
      << waited_ms << " ms for ranks [";
  for (size_t i = 0; i < missing_ranks.size(); ++i) out << (i ? "," : "") << missing_ranks[i];
  out << "] (members [";
  for (size_t i = 0; i < missing_members.size(); ++i) {
    out << (i ? "," : "") << missing_members[i];
  }
  out << "]) at bucket " << bucket << " offset " << offset;
  return out.str();
}

Communicator::Communicator(Transport* transport, CommunicatorOptions options)
    : transport_(transport), options_(options) {
  WLA3_CHECK(transport_ != nullptr);
  Status s = options_.Validate();
  WLA3_CHECK(s.ok()) << s.ToString();
  last_stall_.missing_ranks.reserve(kMaxMembers);
  last_stall_.missing_members.reserve(kMaxMembers);
}

Status Communicator::SetGeneration(uint32_t generation, std::vector<uint16_t> members,
                                   Deadline connect_deadline) {
  std::sort(members.begin(), members.end());
  if (std::adjacent_find(members.begin(), members.end()) != members.end()) {
    return Status::InvalidArgument("collective generation " + std::to_string(generation) +
                                   ": duplicate member id");
  }
  uint64_t view = 0;
  int rank = -1;
  std::vector<uint16_t> peers;
  for (size_t i = 0; i < members.size(); ++i) {
    if (members[i] >= kMaxMembers) {
      return Status::InvalidArgument("collective member id " + std::to_string(members[i]) +
                                     " >= " + std::to_string(kMaxMembers));
    }
    view |= uint64_t{1} << members[i];
    if (members[i] == transport_->member()) {
      rank = static_cast<int>(i);
    } else {
      peers.push_back(members[i]);
    }
  }
  if (rank < 0) {
    return Status::InvalidArgument("collective generation " + std::to_string(generation) +
                                   " does not contain this member (" +
                                   std::to_string(transport_->member()) + ")");
  }
  WLA3_RETURN_IF_ERROR(transport_->Connect(peers, connect_deadline));
  generation_ = generation;
  members_ = std::move(members);
  view_ = view;
  rank_ = rank;
  next_op_ = 0;
  return Status::Ok();
}

int Communicator::window() const {
  return std::max(1, std::min(options_.window, transport_->stream_depth() - 1));
}

Status Communicator::ReceiveBounded(uint16_t src, Channel channel, Received* out,
                                    int64_t* waited_ms) {
  const int64_t t0 = MonotonicNanos();
  const Deadline end = Deadline::InMillis(options_.timeout_ms);
  while (true) {
    const Deadline slice = options_.abort_check
                               ? Deadline::InMillis(std::min<int64_t>(
                                     options_.poll_ms, end.Remaining().count() / 1000000 + 1))
                               : end;
    Status s = transport_->Receive(src, channel, generation_, slice, out);
    *waited_ms = (MonotonicNanos() - t0) / 1000000;
    if (s.code() != Code::kTimeout) return s;
    if (end.Expired()) return s;
    if (options_.abort_check) WLA3_RETURN_IF_ERROR(options_.abort_check());
  }
}

Status Communicator::SendBounded(Channel channel, const ChunkHeader& header, const float* data) {
  const Deadline end = Deadline::InMillis(options_.timeout_ms);
  while (true) {
    const Deadline slice = options_.abort_check
                               ? Deadline::InMillis(std::min<int64_t>(
                                     options_.poll_ms, end.Remaining().count() / 1000000 + 1))
                               : end;
    Status s = transport_->Send(channel, header, data, slice);
    if (s.code() != Code::kTimeout) return s;
    if (end.Expired()) {
      return Status::Timeout("collective gen " + std::to_string(generation_) + " step " +
                             std::to_string(header.step) + " op " + std::to_string(header.op) +
                             " bucket " + std::to_string(header.bucket) + ": " + s.message());
    }
    if (options_.abort_check) WLA3_RETURN_IF_ERROR(options_.abort_check());
  }
}

Status Communicator::Stall(StallReport report, int64_t waited_ms) {
  last_stall_ = std::move(report);
  return Status::Timeout(last_stall_.ToString(waited_ms));
}

ChunkHeader MakeHeader(const Communicator& comm, ChunkKind kind, uint64_t step, uint32_t op,
                       uint32_t bucket, uint32_t offset, uint32_t count, uint32_t bucket_floats,
                       uint16_t dst) {
  ChunkHeader h;
  h.job = comm.transport()->job();
  h.generation = comm.generation();
  h.step = step;
  h.op = op;
  h.bucket = bucket;
  h.src = comm.transport()->member();
  h.dst = dst;
  h.kind = kind;
  h.offset = offset;
  h.count = count;
  h.bucket_floats = bucket_floats;
  return h;
}

}  // namespace wla3::collective
