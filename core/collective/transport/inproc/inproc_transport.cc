#include <algorithm>
#include <condition_variable>
#include <cstring>
#include <map>
#include <mutex>
#include <tuple>
#include <vector>

#include "wla3/collective/transport/inproc.h"
#include "wla3/common/check.h"

namespace wla3::collective {

// A bounded FIFO of chunk slots between one source and one destination.
struct Stream {
  explicit Stream(const InprocOptions& o)
      : headers(o.depth), slots(o.depth, std::vector<float>(o.chunk_floats)) {}
  std::vector<ChunkHeader> headers;
  std::vector<std::vector<float>> slots;
  int head = 0;
  int count = 0;
  bool held = false;
  std::condition_variable cv;
};

struct InprocHub::State {
  explicit State(InprocOptions o) : options(o) {}
  InprocOptions options;
  std::mutex mu;
  // (job, src, dst, channel) -> stream
  std::map<std::tuple<uint64_t, uint16_t, uint16_t, int>, std::unique_ptr<Stream>> streams;
  std::map<std::pair<uint64_t, uint16_t>, std::pair<Presence, int64_t>> presences;
  uint64_t killed = 0;

  Stream* Get(uint64_t job, uint16_t src, uint16_t dst, Channel ch) {
    auto& s = streams[{job, src, dst, static_cast<int>(ch)}];
    if (!s) s = std::make_unique<Stream>(options);
    return s.get();
  }
  bool Killed(uint16_t m) const { return (killed >> m) & 1; }
};

namespace {

class InprocTransport final : public Transport {
 public:
  InprocTransport(std::shared_ptr<InprocHub::State> hub, uint64_t job, uint16_t member)
      : hub_(std::move(hub)), job_(job), member_(member) {}

  uint16_t member() const override { return member_; }
  uint64_t job() const override { return job_; }
  size_t max_chunk_floats() const override { return hub_->options.chunk_floats; }
  int stream_depth() const override { return hub_->options.depth; }
  bool shared_memory() const override { return hub_->options.shared_memory; }
  uint64_t host() const override { return 1; }

  Status Connect(const std::vector<uint16_t>& peers, Deadline deadline) override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    out_bcast_.clear();
    for (uint16_t p : peers) {
      for (Channel ch : {Channel::kBroadcast, Channel::kDirect}) {
        hub_->Get(job_, p, member_, ch);
        Stream* out = hub_->Get(job_, member_, p, ch);
        if (ch == Channel::kBroadcast) out_bcast_.push_back(out);
      }
    }
    return Status::Ok();
  }

  Status Send(Channel ch, const ChunkHeader& header, const float* data,
              Deadline deadline) override {
    WLA3_CHECK_LE(size_t{header.count}, hub_->options.chunk_floats);
    std::unique_lock<std::mutex> lock(hub_->mu);
    if (hub_->Killed(member_)) return Status::Ok();  // a dead process's bytes go nowhere
    Stream* direct = nullptr;
    if (ch == Channel::kDirect) {
      WLA3_CHECK(header.dst != kAllMembers) << "direct chunk without a destination";
      direct = hub_->Get(job_, member_, header.dst, ch);
    }
    auto push = [&](Stream* s) -> Status {
      if (!s->cv.wait_until(lock, deadline.at(),
                            [&] { return s->count < static_cast<int>(s->slots.size()); })) {
        return Status::Timeout("inproc stream from member " + std::to_string(member_) +
                               " is full (a peer stopped reading)");
      }
      const int slot = (s->head + s->count) % static_cast<int>(s->slots.size());
      s->headers[slot] = header;
      s->headers[slot].src = member_;
      std::memcpy(s->slots[slot].data(), data, header.count * sizeof(float));
      ++s->count;
      s->cv.notify_all();
      stats_.chunks_sent++;
      stats_.bytes_sent += header.count * sizeof(float);
      return Status::Ok();
    };
    if (direct != nullptr) return push(direct);
    for (Stream* s : out_bcast_) WLA3_RETURN_IF_ERROR(push(s));
    return Status::Ok();
  }

  Status Receive(uint16_t src, Channel ch, uint32_t min_generation, Deadline deadline,
                 Received* out) override {
    std::unique_lock<std::mutex> lock(hub_->mu);
    Stream* s = hub_->Get(job_, src, member_, ch);
    WLA3_CHECK(!s->held) << "a chunk from member " << src << " is still held";
    while (true) {
      if (hub_->Killed(member_)) return Status::Cancelled("member killed");
      if (!s->cv.wait_until(lock, deadline.at(),
                            [&] { return s->count > 0 || hub_->Killed(member_); })) {
        return Status::Timeout("nothing from member " + std::to_string(src));
      }
      if (s->count == 0) continue;
      const ChunkHeader& h = s->headers[s->head];
      if (h.job != job_ || h.generation < min_generation) {
        stats_.stale_dropped++;
        s->head = (s->head + 1) % static_cast<int>(s->slots.size());
        --s->count;
        s->cv.notify_all();
        continue;
      }
      s->held = true;
      out->header = h;
      out->data = s->slots[s->head].data();
      out->slot = s->head;
      out->src = src;
      out->channel = ch;
      stats_.chunks_received++;
      stats_.bytes_received += h.count * sizeof(float);
      return Status::Ok();
    }
  }

  Status Release(Received* r) override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    Stream* s = hub_->Get(job_, r->src, member_, r->channel);
    WLA3_CHECK(s->held && s->head == r->slot) << "release of a chunk not held";
    s->held = false;
    s->head = (s->head + 1) % static_cast<int>(s->slots.size());
    --s->count;
    s->cv.notify_all();
    r->slot = -1;
    r->data = nullptr;
    return Status::Ok();
  }

  Status PublishPresence(const Presence& p) override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    if (hub_->Killed(member_)) return Status::Ok();
    Presence copy = p;
    copy.member = member_;
    copy.host = 1;
    hub_->presences[{job_, member_}] = {copy, MonotonicNanos()};
    return Status::Ok();
  }

  void ReadPresences(std::vector<Presence>* out) override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    out->clear();
    const int64_t now = MonotonicNanos();
    for (const auto& [key, value] : hub_->presences) {
      if (key.first != job_) continue;
      out->push_back(value.first);
      out->back().age_ms = (now - value.second) / 1000000;
    }
  }

  TransportStats stats() const override {
    std::lock_guard<std::mutex> lock(hub_->mu);
    return stats_;
  }

 private:
  std::shared_ptr<InprocHub::State> hub_;
  const uint64_t job_;
  const uint16_t member_;
  std::vector<Stream*> out_bcast_;
  TransportStats stats_;
};

}  // namespace

InprocHub::InprocHub(InprocOptions options) : state_(std::make_shared<State>(options)) {
  WLA3_CHECK(options.chunk_floats >= 1 && options.chunk_floats <= kMaxChunkFloats);
  WLA3_CHECK_GE(options.depth, 2);
}

InprocHub::~InprocHub() = default;

std::unique_ptr<Transport> InprocHub::Join(uint64_t job, uint16_t member) {
  WLA3_CHECK_LT(int{member}, kMaxMembers);
  return std::make_unique<InprocTransport>(state_, job, member);
}

void InprocHub::Kill(uint16_t member) {
  std::lock_guard<std::mutex> lock(state_->mu);
  state_->killed |= uint64_t{1} << member;
  for (auto& [key, stream] : state_->streams) stream->cv.notify_all();
}

}  // namespace wla3::collective
