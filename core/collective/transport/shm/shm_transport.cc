// POSIX shared-memory chunk streams (see include/wla3/collective/transport/shm.h).
#include <fcntl.h>
#include <immintrin.h>
#include <sys/file.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "wla3/collective/transport/shm.h"
#include "wla3/common/check.h"
#include "wla3/common/file.h"
#include "wla3/common/log.h"

namespace wla3::collective {

Status ShmTransportOptions::Validate() const {
  WLA3_RETURN_IF_ERROR(dds.Validate());
  if (depth < 2 || depth > 1024)
    return Status::InvalidArgument("ShmTransportOptions::depth must be in [2, 1024]");
  if (chunk_floats < 1 || chunk_floats > kMaxChunkFloats) {
    return Status::InvalidArgument("ShmTransportOptions::chunk_floats must be in [1, 262144]");
  }
  if (spin_us < 0) return Status::InvalidArgument("ShmTransportOptions::spin_us must be >= 0");
  return Status::Ok();
}

namespace {

constexpr uint64_t kMagic = 0x776c613363686d31ull;  // "wla3chm1"
constexpr uint64_t kDetached = ~uint64_t{0};

// The shared header of one ring. Counters live on their own cache lines: the writer
// spins on the cursors and the readers on write_seq.
struct alignas(64) RingHeader {
  std::atomic<uint64_t> magic;  // set last by the creator: the ring is ready
  uint32_t depth;
  uint32_t chunk_floats;
  uint64_t slot_bytes;
  alignas(64) std::atomic<uint64_t> write_seq;
  struct alignas(64) Cursor {
    std::atomic<uint64_t> value;
  };
  Cursor cursor[kMaxMembers];  // next sequence each reader will read, kDetached if none
};

struct alignas(64) SlotHeader {
  ChunkHeader header;
};

size_t SlotBytes(size_t chunk_floats) {
  return (sizeof(SlotHeader) + chunk_floats * sizeof(float) + 63) / 64 * 64;
}

// A mapped ring; the creator (writer) holds an exclusive flock(2) on it for its life
// (RemoveDeadShmRings's sign of a live writer) and unlinks it on destruction.
class Ring {
 public:
  ~Ring() {
    if (base_ != nullptr) munmap(base_, bytes_);
    if (owner_) shm_unlink(name_.c_str());
    if (lock_fd_ >= 0) close(lock_fd_);
  }

  static Expected<std::unique_ptr<Ring>> Create(const std::string& name, int depth,
                                                size_t chunk_floats) {
    auto r = std::unique_ptr<Ring>(new Ring());
    r->name_ = name;
    r->bytes_ = sizeof(RingHeader) + depth * SlotBytes(chunk_floats);
    shm_unlink(name.c_str());  // a segment left by a killed writer of the same name
    int fd = shm_open(name.c_str(), O_CREAT | O_EXCL | O_RDWR | O_CLOEXEC, 0600);
    if (fd < 0) return Status::IoError("shm_open " + name + ": " + std::strerror(errno));
    r->owner_ = true;
    r->lock_fd_ = fd;
    if (flock(fd, LOCK_EX | LOCK_NB) != 0)
      return Status::IoError("flock " + name + ": " + std::strerror(errno));
    if (ftruncate(fd, static_cast<off_t>(r->bytes_)) != 0)
      return Status::IoError("ftruncate " + name + ": " + std::strerror(errno));
    void* p = mmap(nullptr, r->bytes_, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    if (p == MAP_FAILED) return Status::IoError("mmap " + name + ": " + std::strerror(errno));
    r->base_ = static_cast<char*>(p);
    // Touch every page now, so that no chunk ever pays a first-touch fault.
    std::memset(r->base_, 0, r->bytes_);
    RingHeader* h = r->header();
    h->depth = static_cast<uint32_t>(depth);
    h->chunk_floats = static_cast<uint32_t>(chunk_floats);
    h->slot_bytes = SlotBytes(chunk_floats);
    h->write_seq.store(0, std::memory_order_relaxed);
    for (auto& c : h->cursor) c.value.store(kDetached, std::memory_order_relaxed);
    h->magic.store(kMagic, std::memory_order_release);
    return r;
  }

  // Opens a ring another process created; NotFound until it exists and is ready.
  static Expected<std::unique_ptr<Ring>> Open(const std::string& name) {
    int fd = shm_open(name.c_str(), O_RDWR, 0600);
    if (fd < 0) return Status::NotFound("shm " + name);
    struct stat st;
    if (fstat(fd, &st) != 0 || st.st_size < static_cast<off_t>(sizeof(RingHeader))) {
      close(fd);
      return Status::NotFound("shm " + name + " not sized yet");
    }
    auto r = std::unique_ptr<Ring>(new Ring());
    r->name_ = name;
    r->bytes_ = static_cast<size_t>(st.st_size);
    void* p = mmap(nullptr, r->bytes_, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
    close(fd);
    if (p == MAP_FAILED) return Status::IoError("mmap " + name + ": " + std::strerror(errno));
    r->base_ = static_cast<char*>(p);
    if (r->header()->magic.load(std::memory_order_acquire) != kMagic) {
      return Status::NotFound("shm " + name + " not ready");
    }
    if (sizeof(RingHeader) + r->header()->depth * r->header()->slot_bytes > r->bytes_) {
      return Status::Corruption("shm " + name + " is smaller than its header says");
    }
    return r;
  }

  RingHeader* header() { return reinterpret_cast<RingHeader*>(base_); }
  SlotHeader* slot(uint64_t seq) {
    return reinterpret_cast<SlotHeader*>(base_ + sizeof(RingHeader) +
                                         (seq % header()->depth) * header()->slot_bytes);
  }
  float* data(uint64_t seq) { return reinterpret_cast<float*>(slot(seq) + 1); }

 private:
  Ring() = default;
  std::string name_;
  char* base_ = nullptr;
  size_t bytes_ = 0;
  bool owner_ = false;
  int lock_fd_ = -1;  // the writer's open descriptor, which holds the flock
};

// Spins for spin_ns, then yields up to 10 ms, then sleeps, until `ready()` or the deadline.
template <typename F>
bool WaitFor(F ready, int64_t spin_ns, const Deadline& deadline) {
  const int64_t t0 = MonotonicNanos();
  for (uint32_t i = 0;; ++i) {
    if (ready()) return true;
    if ((i & 63) == 0) {
      const int64_t waited = MonotonicNanos() - t0;
      if (deadline.Expired()) return ready();
      // Yielding keeps this process runnable (a sleeper loses its slot to whatever else
      // runs on a busy host and wakes late); sleep only once a wait is clearly long.
      if (waited > 10'000'000) {
        std::this_thread::sleep_for(std::chrono::microseconds(50));
      } else if (waited > spin_ns) {
        std::this_thread::yield();
      }
    }
    _mm_pause();
  }
}

class ShmTransport final : public Transport {
 public:
  ShmTransport(const ShmTransportOptions& o, std::unique_ptr<Transport> control)
      : o_(o), control_(std::move(control)) {
    std::ostringstream p;
    p << "/wla3c." << o.dds.domain << "." << std::hex << o.dds.job << std::dec << ".m";
    prefix_ = p.str();
  }

  Status Init() {
    WLA3_ASSIGN_OR_RETURN(out_all_, Ring::Create(prefix_ + std::to_string(member()) + ".all",
                                                 o_.depth, o_.chunk_floats));
    return Status::Ok();
  }

  uint16_t member() const override { return o_.dds.member; }
  uint64_t job() const override { return o_.dds.job; }
  size_t max_chunk_floats() const override { return o_.chunk_floats; }
  int stream_depth() const override { return o_.depth; }
  bool shared_memory() const override { return true; }
  uint64_t host() const override { return control_->host(); }

  Status Connect(const std::vector<uint16_t>& peers, Deadline deadline) override {
    const uint16_t me = member();
    for (uint16_t p : peers) {
      if (!out_direct_.count(p)) {
        WLA3_ASSIGN_OR_RETURN(
            out_direct_[p], Ring::Create(prefix_ + std::to_string(me) + ".to.m" + std::to_string(p),
                                         o_.depth, o_.chunk_floats));
      }
    }
    // Attach as a reader to every peer's rings (they may not exist yet).
    for (uint16_t p : peers) {
      for (Channel ch : {Channel::kBroadcast, Channel::kDirect}) {
        auto& in = ch == Channel::kBroadcast ? in_all_ : in_direct_;
        if (in.count(p)) continue;
        const std::string name =
            prefix_ + std::to_string(p) +
            (ch == Channel::kBroadcast ? ".all" : ".to.m" + std::to_string(me));
        while (true) {
          auto ring = Ring::Open(name);
          if (ring.ok()) {
            in[p].ring = std::move(*ring);
            break;
          }
          if (ring.status().code() != Code::kNotFound) return ring.status();
          if (deadline.Expired()) {
            return Status::Timeout("collective shared-memory stream " + name + " of member " +
                                   std::to_string(p) + " did not appear");
          }
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
        RingHeader* h = in[p].ring->header();
        if (h->chunk_floats != o_.chunk_floats) {
          return Status::InvalidArgument("member " + std::to_string(p) + " uses chunks of " +
                                         std::to_string(h->chunk_floats) + " floats, this one " +
                                         std::to_string(o_.chunk_floats));
        }
        uint64_t expected = kDetached;
        h->cursor[me].value.compare_exchange_strong(
            expected, h->write_seq.load(std::memory_order_acquire), std::memory_order_acq_rel);
      }
    }
    // Writes start only once every peer reads this member's rings.
    readers_ = peers;
    while (true) {
      std::vector<uint16_t> missing;
      for (uint16_t p : peers) {
        if (out_all_->header()->cursor[p].value.load(std::memory_order_acquire) == kDetached ||
            out_direct_[p]->header()->cursor[p].value.load(std::memory_order_acquire) ==
                kDetached) {
          missing.push_back(p);
        }
      }
      if (missing.empty()) return Status::Ok();
      if (deadline.Expired()) {
        std::ostringstream out;
        out << "collective shared-memory streams of member " << me << " not attached by members [";
        for (size_t i = 0; i < missing.size(); ++i) out << (i ? "," : "") << missing[i];
        out << "]";
        return Status::Timeout(out.str());
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  }

  Status Send(Channel ch, const ChunkHeader& header, const float* data,
              Deadline deadline) override {
    WLA3_CHECK_LE(size_t{header.count}, o_.chunk_floats);
    Ring* ring = out_all_.get();
    const uint16_t* readers = readers_.data();
    size_t nreaders = readers_.size();
    if (ch == Channel::kDirect) {
      auto it = out_direct_.find(header.dst);
      WLA3_CHECK(it != out_direct_.end()) << "no stream to member " << header.dst;
      ring = it->second.get();
      readers = &it->first;
      nreaders = 1;
    }
    RingHeader* h = ring->header();
    const uint64_t seq = h->write_seq.load(std::memory_order_relaxed);
    const uint64_t depth = h->depth;
    auto has_room = [&] {
      for (size_t i = 0; i < nreaders; ++i) {
        const uint64_t c = h->cursor[readers[i]].value.load(std::memory_order_acquire);
        if (c != kDetached && seq - c >= depth) return false;
      }
      return true;
    };
    if (!WaitFor(has_room, o_.spin_us * 1000, deadline)) {
      return Status::Timeout("collective stream from member " + std::to_string(member()) +
                             " is full (a peer stopped reading)");
    }
    SlotHeader* slot = ring->slot(seq);
    slot->header = header;
    slot->header.src = member();
    std::memcpy(ring->data(seq), data, header.count * sizeof(float));
    h->write_seq.store(seq + 1, std::memory_order_release);
    stats_.chunks_sent++;
    stats_.bytes_sent += header.count * sizeof(float);
    return Status::Ok();
  }

  Status Receive(uint16_t src, Channel ch, uint32_t min_generation, Deadline deadline,
                 Received* out) override {
    auto& in = ch == Channel::kBroadcast ? in_all_ : in_direct_;
    auto it = in.find(src);
    WLA3_CHECK(it != in.end()) << "no stream from member " << src << " (Connect first)";
    In& s = it->second;
    WLA3_CHECK(!s.held) << "a chunk from member " << src << " is still held";
    RingHeader* h = s.ring->header();
    std::atomic<uint64_t>& cursor = h->cursor[member()].value;
    while (true) {
      const uint64_t c = cursor.load(std::memory_order_relaxed);
      if (!WaitFor([&] { return h->write_seq.load(std::memory_order_acquire) > c; },
                   o_.spin_us * 1000, deadline)) {
        return Status::Timeout("nothing from member " + std::to_string(src));
      }
      const ChunkHeader& got = s.ring->slot(c)->header;
      if (got.job != job() || got.generation < min_generation || got.count > o_.chunk_floats) {
        stats_.stale_dropped++;
        cursor.store(c + 1, std::memory_order_release);
        continue;
      }
      s.held = true;
      out->header = got;
      out->data = s.ring->data(c);
      out->slot = static_cast<int>(c % h->depth);
      out->src = src;
      out->channel = ch;
      stats_.chunks_received++;
      stats_.bytes_received += got.count * sizeof(float);
      return Status::Ok();
    }
  }

  Status Release(Received* r) override {
    auto& in = r->channel == Channel::kBroadcast ? in_all_ : in_direct_;
    In& s = in.at(r->src);
    WLA3_CHECK(s.held) << "release of a chunk not held";
    std::atomic<uint64_t>& cursor = s.ring->header()->cursor[member()].value;
    cursor.store(cursor.load(std::memory_order_relaxed) + 1, std::memory_order_release);
    s.held = false;
    r->slot = -1;
    r->data = nullptr;
    return Status::Ok();
  }

  Status PublishPresence(const Presence& p) override { return control_->PublishPresence(p); }
  void ReadPresences(std::vector<Presence>* out) override { control_->ReadPresences(out); }
  TransportStats stats() const override { return stats_; }

 private:
  struct In {
    std::unique_ptr<Ring> ring;
    bool held = false;
  };

  ShmTransportOptions o_;
  std::unique_ptr<Transport> control_;
  std::string prefix_;
  std::unique_ptr<Ring> out_all_;
  std::map<uint16_t, std::unique_ptr<Ring>> out_direct_;
  std::map<uint16_t, In> in_all_, in_direct_;
  std::vector<uint16_t> readers_;
  TransportStats stats_;
};

}  // namespace

ShmRingCleanup RemoveDeadShmRings(const std::string& dir, std::chrono::seconds min_age) {
  ShmRingCleanup out;
  std::error_code ec;
  const std::time_t now = std::time(nullptr);
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind("wla3c.", 0) != 0) continue;
    const std::string path = dir + "/" + name;
    struct stat st {};
    if (::lstat(path.c_str(), &st) != 0 || !S_ISREG(st.st_mode)) continue;
    if (now - st.st_mtime < min_age.count()) continue;  // perhaps not yet locked
    if (!NobodyHoldsLock(path)) continue;               // its writer lives
    if (::unlink(path.c_str()) == 0) {
      ++out.rings_removed;
      out.bytes_freed += uint64_t(st.st_blocks) * 512u;
    }
  }
  return out;
}

Expected<std::unique_ptr<Transport>> CreateShmTransport(const ShmTransportOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  static std::once_flag once;
  std::call_once(once, [] {
    const ShmRingCleanup c = RemoveDeadShmRings();
    if (c.rings_removed > 0)
      WLA3_LOG(kInfo, "collective") << "removed " << c.rings_removed
                                    << " shared-memory rings of dead members ("
                                    << c.bytes_freed / (1024 * 1024) << " MiB freed)";
  });
  DdsTransportOptions d = options.dds;
  // The DDS side carries only heartbeats. Its unused chunk streams are of the network
  // kind: a data-sharing writer maps a pool in /dev/shm that a killed member leaves
  // behind (Fast DDS removes it only on a clean exit, and no lock shows a dead owner).
  d.mode = DdsMode::kNetwork;
  // Every member is on this host.
  if (d.interfaces.empty()) d.interfaces = {"127.0.0.1"};
  d.depth = 2;
  d.chunk_floats = 1;
  WLA3_ASSIGN_OR_RETURN(std::unique_ptr<Transport> control, CreateDdsTransport(d));
  auto t = std::make_unique<ShmTransport>(options, std::move(control));
  WLA3_RETURN_IF_ERROR(t->Init());
  return std::unique_ptr<Transport>(std::move(t));
}

}  // namespace wla3::collective
