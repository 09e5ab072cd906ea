// Fuzz target: what the collective algorithms do with the chunks their peers send
// (Allreduce with publish-all and with the ring, Reduce, Broadcast), for member 0 of a
// three-member generation. A peer's chunk is the header this member last sent, with the
// peer as source and any of its fields replaced by the input's values, and the input's
// bytes as its floats (NaN and infinities included). Each collective must finish or fail
// with a Status; a crash, a read or write out of bounds or a sanitizer report is a bug.
//
// The scripted transport keeps the guarantees every real transport gives its algorithms
// (transport.h): a chunk's job is this job, its generation is at least the one asked for
// (older ones are dropped, as the DDS transport drops them), its count is at most
// max_chunk_floats and its data holds count floats. When the input runs out, a receive
// finds nothing and the collective's abort check ends the wait at once.
#include <fuzzer/FuzzedDataProvider.h>

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <deque>
#include <vector>

#include "wla3/collective/allreduce.h"
#include "wla3/collective/broadcast.h"
#include "wla3/collective/communicator.h"
#include "wla3/collective/reduce.h"
#include "wla3/collective/transport.h"

namespace {

using namespace wla3::collective;  // NOLINT: a fuzz target of this one library
using wla3::Deadline;
using wla3::Status;

constexpr uint64_t kJob = 0x5eed;
constexpr size_t kChunkFloats = 256;
constexpr uint32_t kGeneration = 3;

class ScriptedPeers final : public Transport {
 public:
  ScriptedPeers(FuzzedDataProvider* in, bool shared) : in_(in), shared_(shared) {}

  uint16_t member() const override { return 0; }
  uint64_t job() const override { return kJob; }
  size_t max_chunk_floats() const override { return kChunkFloats; }
  int stream_depth() const override { return 16; }
  bool shared_memory() const override { return shared_; }
  Status Connect(const std::vector<uint16_t>&, Deadline) override { return Status::Ok(); }

  Status Send(Channel, const ChunkHeader& header, const float* data, Deadline) override {
    last_sent_ = header;
    last_sent_.src = 0;
    float sink = 0;
    for (uint32_t i = 0; i < header.count; ++i) sink += data[i];  // reads what it was given
    (void)sink;
    return Status::Ok();
  }

  Status Receive(uint16_t src, Channel, uint32_t min_generation, Deadline, Received* out) override {
    while (in_->remaining_bytes() > 0) {
      ChunkHeader h = last_sent_;
      h.src = src;
      h.job = kJob;
      const uint8_t change = in_->ConsumeIntegral<uint8_t>();
      if (change & 1) h.generation = in_->ConsumeIntegral<uint32_t>();
      if (change & 2) h.op = in_->ConsumeIntegral<uint32_t>();
      if (change & 4) h.bucket = in_->ConsumeIntegral<uint32_t>();
      if (change & 8) h.offset = in_->ConsumeIntegral<uint32_t>();
      if (change & 16) h.count = in_->ConsumeIntegral<uint32_t>();
      if (change & 32) h.bucket_floats = in_->ConsumeIntegral<uint32_t>();
      if (change & 64) h.kind = static_cast<ChunkKind>(in_->ConsumeIntegral<uint32_t>());
      if (change & 128) h.step = in_->ConsumeIntegral<uint64_t>();
      if (h.generation < min_generation) continue;  // the transport drops it
      h.count %= kChunkFloats + 1;
      held_.assign(h.count, 0.0f);
      const std::vector<uint8_t> bytes = in_->ConsumeBytes<uint8_t>(h.count * sizeof(float));
      if (!bytes.empty()) std::memcpy(held_.data(), bytes.data(), bytes.size());
      out->header = h;
      out->data = held_.data();
      out->slot = 0;
      out->src = src;
      return Status::Ok();
    }
    return Status::Timeout("the input ran out");
  }
  Status Release(Received* r) override {
    r->data = nullptr;
    r->slot = -1;
    return Status::Ok();
  }

  Status PublishPresence(const Presence&) override { return Status::Ok(); }
  void ReadPresences(std::vector<Presence>* out) override { out->clear(); }
  uint64_t host() const override { return 1; }
  TransportStats stats() const override { return {}; }

 private:
  FuzzedDataProvider* in_;
  bool shared_;
  ChunkHeader last_sent_;
  std::vector<float> held_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzedDataProvider in(data, size);
  const int which = in.ConsumeIntegralInRange(0, 3);
  const size_t n = in.ConsumeIntegralInRange<size_t>(1, 2048);
  const size_t bucket = in.ConsumeIntegralInRange<size_t>(1, n);
  const int root = in.ConsumeIntegralInRange(0, 2);
  const uint64_t step = in.ConsumeIntegral<uint8_t>();
  ScriptedPeers peers(&in, which == 0);
  CommunicatorOptions o;
  o.timeout_ms = 1000;
  o.poll_ms = 1;
  o.abort_check = [&in] {
    return in.remaining_bytes() > 0 ? Status::Ok() : Status::Unavailable("the input ran out");
  };
  Communicator comm(&peers, o);
  if (!comm.SetGeneration(kGeneration, {0, 1, 2}, Deadline::InMillis(1000)).ok()) __builtin_trap();
  std::vector<float> buffer(n, 1.0f);
  // Two calls, so that a second operation follows whatever the first left behind.
  for (int call = 0; call < 2; ++call) {
    Status s;
    if (which <= 1) {
      AllreduceOptions ao;
      ao.algorithm = which == 0 ? AllreduceAlgorithm::kPublishAll : AllreduceAlgorithm::kRing;
      ao.bucket_floats = bucket;
      s = Allreduce(&comm, ao).Run(buffer.data(), n, step + call);
    } else if (which == 2) {
      s = Reduce(&comm).Run(root, buffer.data(), n, step + call);
    } else {
      s = Broadcast(&comm).Run(root, buffer.data(), n, step + call);
    }
    if (!s.ok()) break;
  }
  return 0;
}
