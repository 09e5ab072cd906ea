#include "wla3/collective/allreduce.h"

#include <algorithm>
#include <cstring>

#include "internal.h"
#include "wla3/common/check.h"

namespace wla3::collective {
namespace {

size_t ChunksOf(size_t n, size_t chunk) { return (n + chunk - 1) / chunk; }

}  // namespace

void SumInOrder(const float* const* src, int k, float* out, size_t n) {
  // Each element's sum is formed left to right in a register before `out` is written,
  // so the result does not depend on vector width and `out` may alias a source.
  switch (k) {
    case 1:
      if (out != src[0]) std::memmove(out, src[0], n * sizeof(float));
      return;
    case 2: {
      const float* a = src[0];
      const float* b = src[1];
      for (size_t i = 0; i < n; ++i) out[i] = a[i] + b[i];
      return;
    }
    case 3: {
      const float* a = src[0];
      const float* b = src[1];
      const float* c = src[2];
      for (size_t i = 0; i < n; ++i) out[i] = (a[i] + b[i]) + c[i];
      return;
    }
    case 4: {
      const float* a = src[0];
      const float* b = src[1];
      const float* c = src[2];
      const float* d = src[3];
      for (size_t i = 0; i < n; ++i) out[i] = ((a[i] + b[i]) + c[i]) + d[i];
      return;
    }
    default: {
      constexpr size_t kBlock = 512;
      float acc[kBlock];
      for (size_t base = 0; base < n; base += kBlock) {
        const size_t m = std::min(kBlock, n - base);
        for (size_t i = 0; i < m; ++i) acc[i] = src[0][base + i];
        for (int r = 1; r < k; ++r) {
          const float* s = src[r] + base;
          for (size_t i = 0; i < m; ++i) acc[i] += s[i];
        }
        std::memcpy(out + base, acc, m * sizeof(float));
      }
    }
  }
}

Allreduce::Allreduce(Communicator* comm, AllreduceOptions options)
    : comm_(comm), options_(options), held_(kMaxMembers), sources_(kMaxMembers) {
  WLA3_CHECK(comm_ != nullptr);
  WLA3_CHECK_GE(options_.bucket_floats, size_t{1});
}

AllreduceAlgorithm Allreduce::resolved_algorithm() const {
  if (options_.algorithm != AllreduceAlgorithm::kAuto) return options_.algorithm;
  return comm_->transport()->shared_memory() ? AllreduceAlgorithm::kPublishAll
                                             : AllreduceAlgorithm::kRing;
}

Status Allreduce::Run(float* data, size_t n, uint64_t step) {
  const uint32_t op = comm_->NextOp();
  if (comm_->world() == 1) return Status::Ok();
  const size_t buckets = ChunksOf(n, options_.bucket_floats);
  for (size_t b = 0; b < buckets; ++b) {
    const size_t off = b * options_.bucket_floats;
    WLA3_RETURN_IF_ERROR(Bucket(op, static_cast<uint32_t>(b), data + off,
                                std::min(options_.bucket_floats, n - off), step));
  }
  return Status::Ok();
}

Status Allreduce::RunBucket(uint32_t bucket, float* data, size_t n, uint64_t step) {
  const uint32_t op = comm_->NextOp();
  if (comm_->world() == 1) return Status::Ok();
  return Bucket(op, bucket, data, n, step);
}

Status Allreduce::Bucket(uint32_t op, uint32_t bucket, float* data, size_t n, uint64_t step) {
  if (n == 0) return Status::Ok();
  WLA3_CHECK_LE(n, size_t{UINT32_MAX});
  if (resolved_algorithm() == AllreduceAlgorithm::kRing) return Ring(op, bucket, data, n, step);
  return PublishAll(op, bucket, data, n, step);
}

namespace {

// Releases every held chunk; returns the first error.
Status ReleaseHeld(Transport* t, std::vector<Received>& held, int world, int skip) {
  Status first;
  for (int r = 0; r < world; ++r) {
    if (r == skip || held[r].slot < 0) continue;
    Status s = t->Release(&held[r]);
    held[r].slot = -1;
    if (first.ok() && !s.ok()) first = s;
  }
  return first;
}

}  // namespace

Status Allreduce::PublishAll(uint32_t op, uint32_t bucket, float* data, size_t n, uint64_t step) {
  Transport* t = comm_->transport();
  const int world = comm_->world();
  const int me = comm_->rank();
  const size_t chunk = t->max_chunk_floats();
  const size_t chunks = ChunksOf(n, chunk);
  const size_t window = static_cast<size_t>(comm_->window());
  const Channel ch = comm_->transport()->shared_memory() ? Channel::kBroadcast : Channel::kDirect;
  for (int r = 0; r < world; ++r) held_[r].slot = -1;

  auto header = [&](size_t c, uint16_t dst) {
    const size_t off = c * chunk;
    return MakeHeader(*comm_, ChunkKind::kPublish, step, op, bucket, static_cast<uint32_t>(off),
                      static_cast<uint32_t>(std::min(chunk, n - off)), static_cast<uint32_t>(n),
                      dst);
  };
  // Across hosts a broadcast stream costs one send per peer anyway, and direct
  // streams keep the two-rank case on the same links as the ring.
  auto send = [&](size_t c) -> Status {
    if (ch == Channel::kBroadcast) {
      ChunkHeader h = header(c, kAllMembers);
      return comm_->SendBounded(ch, h, data + h.offset);
    }
    for (int r = 0; r < world; ++r) {
      if (r == me) continue;
      ChunkHeader h = header(c, comm_->member(r));
      WLA3_RETURN_IF_ERROR(comm_->SendBounded(ch, h, data + h.offset));
    }
    return Status::Ok();
  };

  size_t sent = 0;
  for (; sent < std::min(window, chunks); ++sent) WLA3_RETURN_IF_ERROR(send(sent));
  for (size_t c = 0; c < chunks; ++c) {
    ChunkHeader want = header(c, kAllMembers);
    for (int r = 0; r < world; ++r) {
      if (r == me) {
        sources_[r] = data + want.offset;
        continue;
      }
      int64_t waited = 0;
      Status s = comm_->ReceiveBounded(comm_->member(r), ch, &held_[r], &waited);
      if (s.code() == Code::kTimeout) {
        // Name every rank still missing, not only the first one waited for.
        StallReport report;
        report.what = "allreduce";
        report.generation = comm_->generation();
        report.step = step;
        report.op = op;
        report.bucket = bucket;
        report.offset = want.offset;
        for (int q = r; q < world; ++q) {
          if (q == me) continue;
          if (q > r && t->Receive(comm_->member(q), ch, comm_->generation(), Deadline::InMillis(0),
                                  &held_[q])
                           .ok()) {
            continue;
          }
          held_[q].slot = -1;
          report.missing_ranks.push_back(q);
          report.missing_members.push_back(comm_->member(q));
        }
        (void)ReleaseHeld(t, held_, world, me);
        return comm_->Stall(std::move(report), waited);
      }
      if (!s.ok()) {
        (void)ReleaseHeld(t, held_, world, me);
        return s;
      }
      want.dst = held_[r].header.dst;
      want.src = held_[r].header.src;
      Status match = internal::CheckChunk("allreduce", held_[r].header, want);
      if (!match.ok()) {
        (void)ReleaseHeld(t, held_, world, me);
        return match;
      }
      sources_[r] = held_[r].data;
    }
    SumInOrder(sources_.data(), world, data + want.offset, want.count);
    WLA3_RETURN_IF_ERROR(ReleaseHeld(t, held_, world, me));
    if (sent < chunks) WLA3_RETURN_IF_ERROR(send(sent++));
  }
  return Status::Ok();
}

Status Allreduce::Ring(uint32_t op, uint32_t bucket, float* data, size_t n, uint64_t step) {
  Transport* t = comm_->transport();
  const int world = comm_->world();
  const int me = comm_->rank();
  const int next = (me + 1) % world;
  const int prev = (me + world - 1) % world;
  const size_t chunk = t->max_chunk_floats();
  const size_t window = static_cast<size_t>(comm_->window());
  auto seg_begin = [&](int k) { return n * static_cast<size_t>(k) / world; };
  auto seg_len = [&](int k) { return seg_begin(k + 1) - seg_begin(k); };

  // One ring step: send segment `ss` to the next rank while receiving segment `rs`
  // from the previous one; `combine` folds each received slice into place.
  auto ring_step = [&](ChunkKind kind, int ss, int rs, bool add) -> Status {
    const size_t s_begin = seg_begin(ss), s_len = seg_len(ss);
    const size_t r_begin = seg_begin(rs), r_len = seg_len(rs);
    const size_t s_chunks = ChunksOf(s_len, chunk), r_chunks = ChunksOf(r_len, chunk);
    auto send = [&](size_t c) {
      const size_t off = s_begin + c * chunk;
      ChunkHeader h = MakeHeader(*comm_, kind, step, op, bucket, static_cast<uint32_t>(off),
                                 static_cast<uint32_t>(std::min(chunk, s_begin + s_len - off)),
                                 static_cast<uint32_t>(n), comm_->member(next));
      return comm_->SendBounded(Channel::kDirect, h, data + off);
    };
    size_t sent = 0;
    for (; sent < std::min(window, s_chunks); ++sent) WLA3_RETURN_IF_ERROR(send(sent));
    for (size_t c = 0; c < r_chunks; ++c) {
      const size_t off = r_begin + c * chunk;
      ChunkHeader want = MakeHeader(*comm_, kind, step, op, bucket, static_cast<uint32_t>(off),
                                    static_cast<uint32_t>(std::min(chunk, r_begin + r_len - off)),
                                    static_cast<uint32_t>(n), t->member());
      Received& got = held_[prev];
      int64_t waited = 0;
      Status s = comm_->ReceiveBounded(comm_->member(prev), Channel::kDirect, &got, &waited);
      if (s.code() == Code::kTimeout) {
        StallReport report;
        report.what = "allreduce";
        report.generation = comm_->generation();
        report.step = step;
        report.op = op;
        report.bucket = bucket;
        report.offset = want.offset;
        report.missing_ranks.push_back(prev);
        report.missing_members.push_back(comm_->member(prev));
        return comm_->Stall(std::move(report), waited);
      }
      WLA3_RETURN_IF_ERROR(s);
      want.src = got.header.src;
      Status match = internal::CheckChunk("allreduce", got.header, want);
      if (!match.ok()) {
        (void)t->Release(&got);
        return match;
      }
      if (add) {
        // The partial sum so far comes first: segment k is summed in the fixed order
        // x_{k+1}, x_{k+2}, ..., x_k on every run.
        const float* srcs[2] = {got.data, data + off};
        SumInOrder(srcs, 2, data + off, want.count);
      } else {
        std::memcpy(data + off, got.data, want.count * sizeof(float));
      }
      WLA3_RETURN_IF_ERROR(t->Release(&got));
      if (sent < s_chunks) WLA3_RETURN_IF_ERROR(send(sent++));
    }
    for (; sent < s_chunks; ++sent) WLA3_RETURN_IF_ERROR(send(sent));
    return Status::Ok();
  };

  for (int s = 0; s < world - 1; ++s) {
    WLA3_RETURN_IF_ERROR(ring_step(ChunkKind::kReduceScatter, (me - s + world) % world,
                                   (me - s - 1 + 2 * world) % world, true));
  }
  for (int s = 0; s < world - 1; ++s) {
    WLA3_RETURN_IF_ERROR(ring_step(ChunkKind::kAllgather, (me + 1 - s + world) % world,
                                   (me - s + world) % world, false));
  }
  return Status::Ok();
}

}  // namespace wla3::collective
