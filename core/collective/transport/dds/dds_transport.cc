// Fast DDS implementation of Transport (see include/wla3/collective/transport/dds.h).
#include <unistd.h>
#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <cstring>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "qos.h"
#include "stable_mapping.h"
#include "wla3/collective/transport/dds.h"
#include "wla3/common/check.h"
#include "wla3/common/hash.h"
#include "wla3/common/log.h"
#include "wla3/dds/checked_type.h"
#include "wla3/dds/participant.h"
#include "wla3/idl/control_topics.h"
#include "wla3_idl/collective.h"
#include "wla3_idl/collectivePubSubTypes.h"

namespace wla3::collective {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::Duration_t;
using eprosima::fastrtps::types::ReturnCode_t;

using dds_qos::ChunkReaderQos;
using dds_qos::ChunkWriterQos;
using dds_qos::Millis;
using dds_qos::ParticipantQos;
using dds_qos::PresenceReaderQos;
using dds_qos::PresenceWriterQos;

FASTDDS_SEQUENCE(ChunkSeq, msg::Chunk);
FASTDDS_SEQUENCE(NetChunkSeq, msg::NetChunk);
FASTDDS_SEQUENCE(PresenceSeq, msg::Presence);

Status DdsTransportOptions::Validate() const {
  if (domain < 0 || domain > 232)
    return Status::InvalidArgument("DdsTransportOptions::domain must be in [0, 232]");
  if (member >= kMaxMembers)
    return Status::InvalidArgument("DdsTransportOptions::member must be < 64");
  if (depth < 2 || depth > 64)
    return Status::InvalidArgument("DdsTransportOptions::depth must be in [2, 64]");
  if (chunk_floats > kMaxChunkFloats) {
    return Status::InvalidArgument(
        "DdsTransportOptions::chunk_floats must be <= 262144 (0: the mode's default)");
  }
  if (participant_lease_ms < 200) {
    return Status::InvalidArgument("DdsTransportOptions::participant_lease_ms must be >= 200");
  }
  if (lease_ms <= 0) return Status::InvalidArgument("DdsTransportOptions::lease_ms must be > 0");
  if (linger_ms < 0) return Status::InvalidArgument("DdsTransportOptions::linger_ms must be >= 0");
  return Status::Ok();
}

namespace {

uint64_t HostHash() {
  char name[256] = {};
  gethostname(name, sizeof(name) - 1);
  return Hash64(std::string_view(name));
}

template <typename Sample>
void FillHeader(Sample* s, const ChunkHeader& h) {
  s->version(msg::kCollectiveVersion);
  s->job(h.job);
  s->generation(h.generation);
  s->step(h.step);
  s->op(h.op);
  s->bucket(h.bucket);
  s->src(h.src);
  s->dst(h.dst);
  s->kind(static_cast<uint32_t>(h.kind));
  s->offset(h.offset);
  s->count(h.count);
  s->bucket_floats(h.bucket_floats);
}

template <typename Sample>
ChunkHeader ReadHeader(const Sample& s) {
  ChunkHeader h;
  h.job = s.job();
  h.generation = s.generation();
  h.step = s.step();
  h.op = s.op();
  h.bucket = s.bucket();
  h.src = s.src();
  h.dst = s.dst();
  h.kind = static_cast<ChunkKind>(s.kind());
  h.offset = s.offset();
  h.count = s.count();
  h.bucket_floats = s.bucket_floats();
  return h;
}

class DdsTransport final : public Transport {
 public:
  explicit DdsTransport(const DdsTransportOptions& o) : o_(o), host_(HostHash()) {
    std::ostringstream job;
    job << std::hex << o.job;
    prefix_ = std::string(idl::kCollectiveTopicPrefix) + job.str() + "/";
    shm_ = o.mode == DdsMode::kSharedMemory;
    if (o_.chunk_floats == 0) o_.chunk_floats = shm_ ? kMaxChunkFloats : kNetChunkFloats;
    net_sample_.data().reserve(o_.chunk_floats);
  }

  ~DdsTransport() override {
    if (participant_ == nullptr) return;
    // Our loans back and our readers gone first: a peer's writer below waits for its
    // readers to leave, and must not wait for ours (every member tears down the same way,
    // so no two members wait for each other).
    for (auto* s : {&in_all_, &in_direct_}) {
      for (auto& [m, stream] : *s) ReturnHeld(stream.get());
    }
    if (subscriber_ != nullptr) {
      subscriber_->delete_contained_entities();
      participant_->delete_subscriber(subscriber_);
    }
    const Deadline linger = Deadline::InMillis(o_.linger_ms);
    std::vector<fdds::DataWriter*> chunk_writers = {out_all_};
    for (auto& [m, w] : out_direct_) chunk_writers.push_back(w);
    if (shm_) {
      // A data-sharing reader acknowledges a chunk when it takes it, before it has read
      // it, and Fast DDS 2.9 unmaps a writer's pool in every reader's process as soon as
      // the writer is gone, loaned samples or not: a peer still summing our last chunk
      // would then read unmapped memory (SIGSEGV). So acknowledgements are not enough;
      // a chunk writer stays until every reader matched to it has been deleted (its
      // member finished, or was lost when its participant lease ran out).
      for (fdds::DataWriter* w : chunk_writers) {
        fdds::PublicationMatchedStatus st;
        while (w != nullptr && !linger.Expired()) {
          w->get_publication_matched_status(st);
          if (st.current_count == 0) break;
          std::this_thread::sleep_for(std::chrono::milliseconds(2));
        }
      }
    } else {
      // A writer deleted with chunks its readers have not received loses them (the last
      // chunks of a broadcast, say): give the readers a bounded moment to acknowledge.
      for (fdds::DataWriter* w : chunk_writers) {
        const int64_t left_ms = linger.Remaining().count() / 1000000;
        if (w != nullptr && left_ms > 0) (void)w->wait_for_acknowledgments(Millis(left_ms));
      }
    }
    if (publisher_ != nullptr) {
      publisher_->delete_contained_entities();
      participant_->delete_publisher(publisher_);
    }
    for (auto& [name, topic] : topics_) participant_->delete_topic(topic);
    if (own_participant_) {
      fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
    }
    dds::ReleaseParticipantId(own_id_);
  }

  Status Init() {
    participant_ = o_.participant;
    if (participant_ == nullptr) {
      // A drawn id, as every wla3 participant has (dds::DrawParticipantId says why).
      own_id_ = dds::DrawParticipantId(o_.domain);
      const fdds::DomainParticipantQos pq = ParticipantQos(o_, shm_, own_id_);
      participant_ =
          fdds::DomainParticipantFactory::get_instance()->create_participant(o_.domain, pq);
      if (participant_ == nullptr) {
        return Status::Unavailable("collective: Fast DDS refused a participant on domain " +
                                   std::to_string(o_.domain));
      }
      own_participant_ = true;
    }
    publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    if (publisher_ == nullptr || subscriber_ == nullptr) {
      return Status::Unavailable("collective: Fast DDS refused a publisher/subscriber");
    }
    chunk_type_ = fdds::TypeSupport(new dds::CheckedType<msg::ChunkPubSubType>());
    net_type_ = fdds::TypeSupport(new dds::CheckedType<msg::NetChunkPubSubType>());
    presence_type_ = fdds::TypeSupport(new dds::CheckedType<msg::PresencePubSubType>());
    for (fdds::TypeSupport* t : {&chunk_type_, &net_type_, &presence_type_}) {
      (void)t->register_type(participant_);
    }
    WLA3_ASSIGN_OR_RETURN(out_all_, MakeWriter(prefix_ + "m" + std::to_string(o_.member) + "/all"));

    // Heartbeats: keep-last, with a finite liveliness lease so that DDS itself also
    // notices a dead member.
    WLA3_ASSIGN_OR_RETURN(fdds::Topic * pt, GetTopic(prefix_ + "presence", presence_type_));
    const fdds::DataWriterQos wq = PresenceWriterQos(o_.lease_ms);
    presence_writer_ = publisher_->create_datawriter(pt, wq);
    const fdds::DataReaderQos rq = PresenceReaderQos(o_.lease_ms);
    presence_reader_ = subscriber_->create_datareader(pt, rq);
    if (presence_writer_ == nullptr || presence_reader_ == nullptr) {
      return Status::Unavailable("collective: Fast DDS refused the presence endpoints");
    }
    presence_in_.length(0);
    return Status::Ok();
  }

  uint16_t member() const override { return o_.member; }
  uint64_t job() const override { return o_.job; }
  size_t max_chunk_floats() const override { return o_.chunk_floats; }
  int stream_depth() const override { return o_.depth; }
  bool shared_memory() const override { return shm_; }
  uint64_t host() const override { return host_; }

  Status Connect(const std::vector<uint16_t>& peers, Deadline deadline) override {
    const std::string me = std::to_string(o_.member);
    for (uint16_t p : peers) {
      const std::string pm = std::to_string(p);
      if (!out_direct_.count(p)) {
        WLA3_ASSIGN_OR_RETURN(out_direct_[p], MakeWriter(prefix_ + "m" + me + "/to/m" + pm));
      }
      if (!in_all_.count(p)) {
        WLA3_ASSIGN_OR_RETURN(in_all_[p], MakeReader(prefix_ + "m" + pm + "/all"));
      }
      if (!in_direct_.count(p)) {
        WLA3_ASSIGN_OR_RETURN(in_direct_[p], MakeReader(prefix_ + "m" + pm + "/to/m" + me));
      }
    }
    // Matched both ways, so that nothing written from now on is missed.
    while (true) {
      std::vector<uint16_t> missing;
      fdds::PublicationMatchedStatus pub;
      fdds::SubscriptionMatchedStatus sub;
      out_all_->get_publication_matched_status(pub);
      const bool all_ok = pub.current_count >= static_cast<int32_t>(peers.size());
      for (uint16_t p : peers) {
        bool ok = all_ok;
        out_direct_[p]->get_publication_matched_status(pub);
        ok = ok && pub.current_count >= 1;
        in_all_[p]->reader->get_subscription_matched_status(sub);
        ok = ok && sub.current_count >= 1;
        in_direct_[p]->reader->get_subscription_matched_status(sub);
        ok = ok && sub.current_count >= 1;
        if (!ok) missing.push_back(p);
      }
      if (missing.empty()) return Status::Ok();
      if (deadline.Expired()) {
        std::ostringstream out;
        out << "collective streams of member " << o_.member << " not matched with members [";
        for (size_t i = 0; i < missing.size(); ++i) out << (i ? "," : "") << missing[i];
        out << "] (domain " << o_.domain << ", " << (shm_ ? "shared memory" : "network")
            << " mode)";
        return Status::Timeout(out.str());
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
  }

  Status Send(Channel ch, const ChunkHeader& header, const float* data,
              Deadline deadline) override {
    WLA3_CHECK_LE(size_t{header.count}, o_.chunk_floats);
    fdds::DataWriter* w = out_all_;
    if (ch == Channel::kDirect) {
      auto it = out_direct_.find(header.dst);
      WLA3_CHECK(it != out_direct_.end())
          << "no stream to member " << header.dst << " (Connect first)";
      w = it->second;
    }
    ChunkHeader h = header;
    h.src = o_.member;
    if (shm_) {
      void* sample = nullptr;
      ReturnCode_t rc = w->loan_sample(sample);
      if (rc != ReturnCode_t::RETCODE_OK) {
        return Status::Internal("collective: loan_sample failed (" + std::to_string(rc()) + ")");
      }
      auto* c = static_cast<msg::Chunk*>(sample);
      FillHeader(c, h);
      std::memcpy(c->data().data(), data, h.count * sizeof(float));
      while (true) {
        rc = w->write(sample, fdds::HANDLE_NIL);
        if (rc == ReturnCode_t::RETCODE_OK) break;
        if (rc != ReturnCode_t::RETCODE_TIMEOUT || deadline.Expired()) {
          w->discard_loan(sample);
          return rc == ReturnCode_t::RETCODE_TIMEOUT
                     ? Status::Timeout("collective stream from member " +
                                       std::to_string(o_.member) +
                                       " is full (a peer stopped reading)")
                     : Status::Internal("collective: write failed (" + std::to_string(rc()) + ")");
        }
      }
    } else {
      FillHeader(&net_sample_, h);
      net_sample_.data().assign(data, data + h.count);  // within reserved capacity
      while (true) {
        ReturnCode_t rc = w->write(&net_sample_, fdds::HANDLE_NIL);
        if (rc == ReturnCode_t::RETCODE_OK) break;
        if (rc != ReturnCode_t::RETCODE_TIMEOUT || deadline.Expired()) {
          return rc == ReturnCode_t::RETCODE_TIMEOUT
                     ? Status::Timeout("collective stream from member " +
                                       std::to_string(o_.member) +
                                       " is full (a peer stopped reading)")
                     : Status::Internal("collective: write failed (" + std::to_string(rc()) + ")");
        }
      }
    }
    std::lock_guard<std::mutex> lock(stats_mu_);
    stats_.chunks_sent++;
    stats_.bytes_sent += h.count * sizeof(float);
    return Status::Ok();
  }

  Status Receive(uint16_t src, Channel ch, uint32_t min_generation, Deadline deadline,
                 Received* out) override {
    auto& streams = ch == Channel::kBroadcast ? in_all_ : in_direct_;
    auto it = streams.find(src);
    WLA3_CHECK(it != streams.end()) << "no stream from member " << src << " (Connect first)";
    Stream* s = it->second.get();
    WLA3_CHECK(!s->held) << "a chunk from member " << src << " is still held";
    while (true) {
      ReturnCode_t rc = TakeOne(s);
      if (rc == ReturnCode_t::RETCODE_OK) {
        const fdds::SampleInfo& info = s->infos[0];
        ChunkHeader h;
        const float* data = nullptr;
        if (shm_) {
          const msg::Chunk& c = s->shm_data[0];
          h = ReadHeader(c);
          data = c.data().data();
        } else {
          const msg::NetChunk& c = s->net_data[0];
          h = ReadHeader(c);
          data = c.data().data();
          if (c.data().size() < h.count) h.job = ~o_.job;  // malformed: drop it
        }
        const uint32_t version = shm_ ? s->shm_data[0].version() : s->net_data[0].version();
        if (!info.valid_data || version != msg::kCollectiveVersion || h.job != o_.job ||
            h.generation < min_generation || h.count > o_.chunk_floats) {
          if (info.valid_data) {
            std::lock_guard<std::mutex> lock(stats_mu_);
            stats_.stale_dropped++;
          }
          ReturnHeld(s);
          continue;
        }
        if (shm_) {
          // Read through a mapping of the stream's own, so that a held chunk stays
          // readable when Fast DDS unmaps its writer's pool (stable_mapping.h).
          Expected<const void*> own = s->mapping.Translate(data, h.count * sizeof(float));
          if (own.ok()) {
            data = static_cast<const float*>(*own);
          } else if (!s->mapping_failed) {
            s->mapping_failed = true;
            WLA3_LOG(kWarning, "collective")
                << "chunks from member " << src << " are read in Fast DDS's own mapping ("
                << own.status().ToString()
                << "): one held after its writer is gone would be unmapped under the reader";
          }
        }
        out->header = h;
        out->data = data;
        out->slot = 0;
        out->src = src;
        out->channel = ch;
        std::lock_guard<std::mutex> lock(stats_mu_);
        stats_.chunks_received++;
        stats_.bytes_received += h.count * sizeof(float);
        return Status::Ok();
      }
      if (rc != ReturnCode_t::RETCODE_NO_DATA) {
        return Status::Internal(
            "collective: take from member " + std::to_string(src) + " failed (" +
            std::to_string(rc()) + "; data " +
            std::to_string(shm_ ? s->shm_data.length() : s->net_data.length()) + "/" +
            std::to_string(shm_ ? s->shm_data.maximum() : s->net_data.maximum()) + ", infos " +
            std::to_string(s->infos.length()) + "/" + std::to_string(s->infos.maximum()) + ")");
      }
      if (deadline.Expired()) {
        return Status::Timeout("nothing from member " + std::to_string(src));
      }
      // Spinning (with yields, so the reader's own delivery thread can run on a busy
      // core) catches a peer that is microseconds behind without paying a futex
      // wake-up; after spin_us the reader blocks.
      const int64_t spin_until = MonotonicNanos() + spin_ns_;
      bool got = false;
      while (!got && MonotonicNanos() < spin_until) {
        got = s->reader->get_unread_count() > 0;
        if (!got) std::this_thread::yield();
      }
      if (!got) {
        const int64_t left = deadline.Remaining().count() / 1000;  // us
        s->reader->wait_for_unread_message(
            Duration_t(0, static_cast<uint32_t>(std::min<int64_t>(left, 20000) * 1000)));
      }
    }
  }

  Status Release(Received* r) override {
    auto& streams = r->channel == Channel::kBroadcast ? in_all_ : in_direct_;
    Stream* s = streams.at(r->src).get();
    WLA3_CHECK(s->held) << "release of a chunk not held";
    bool valid = true;
    if (shm_) valid = s->reader->is_sample_valid(&s->shm_data[0], &s->infos[0]);
    ReturnHeld(s);
    r->slot = -1;
    r->data = nullptr;
    if (!valid) {
      std::lock_guard<std::mutex> lock(stats_mu_);
      stats_.overwritten++;
      return Status::Internal("collective: shared-memory chunk from member " +
                              std::to_string(r->src) +
                              " was overwritten while in use (writer extra_samples too small)");
    }
    return Status::Ok();
  }

  Status PublishPresence(const Presence& p) override {
    std::lock_guard<std::mutex> lock(presence_mu_);
    msg::Presence m;
    m.version(msg::kCollectiveVersion);
    m.job(o_.job);
    m.member(o_.member);
    m.state(static_cast<uint32_t>(p.state));
    m.generation(p.generation);
    m.view(p.view);
    m.committed_step(p.committed_step);
    m.host(host_);
    m.seq(p.seq);
    Presence self = p;
    self.member = o_.member;
    self.host = host_;
    presences_[o_.member] = {self, MonotonicNanos()};
    if (!presence_writer_->write(&m)) {
      return Status::Unavailable("collective: presence write failed");
    }
    return Status::Ok();
  }

  void ReadPresences(std::vector<Presence>* out) override {
    std::lock_guard<std::mutex> lock(presence_mu_);
    while (presence_reader_->take(presence_in_, presence_infos_) == ReturnCode_t::RETCODE_OK) {
      const int64_t now = MonotonicNanos();
      for (fdds::LoanableCollection::size_type i = 0; i < presence_in_.length(); ++i) {
        if (!presence_infos_[i].valid_data) continue;
        const msg::Presence& m = presence_in_[i];
        if (m.version() != msg::kCollectiveVersion || m.job() != o_.job ||
            m.member() >= kMaxMembers || m.member() == o_.member) {
          continue;
        }
        auto& slot = presences_[m.member()];
        if (m.seq() < slot.first.seq) continue;  // reordered older heartbeat
        slot.first.member = m.member();
        slot.first.state = static_cast<PresenceState>(m.state());
        slot.first.generation = m.generation();
        slot.first.view = m.view();
        slot.first.committed_step = m.committed_step();
        slot.first.host = m.host();
        slot.first.seq = m.seq();
        slot.second = now;
      }
      presence_reader_->return_loan(presence_in_, presence_infos_);
    }
    out->clear();
    const int64_t now = MonotonicNanos();
    for (const auto& [member, value] : presences_) {
      out->push_back(value.first);
      out->back().age_ms = (now - value.second) / 1000000;
    }
  }

  TransportStats stats() const override {
    std::lock_guard<std::mutex> lock(stats_mu_);
    return stats_;
  }

 private:
  // One incoming stream: a reader of one source's topic and the sample it holds.
  struct Stream {
    fdds::DataReader* reader = nullptr;
    ChunkSeq shm_data;     // loaned from the writer's shared-memory pool
    NetChunkSeq net_data;  // one owned sample, deserialised into
    fdds::SampleInfoSeq infos;
    bool held = false;
    StableMapping mapping;        // shm: the writer's pool, mapped by this stream too
    bool mapping_failed = false;  // shm: warned that chunks are read in place
  };

  ReturnCode_t TakeOne(Stream* s) {
    ReturnCode_t rc = shm_ ? s->reader->take(s->shm_data, s->infos, 1)
                           : s->reader->take(s->net_data, s->infos, 1);
    if (rc == ReturnCode_t::RETCODE_OK) s->held = true;
    return rc;
  }

  void ReturnHeld(Stream* s) {
    if (!s->held) return;
    if (shm_) {
      s->reader->return_loan(s->shm_data, s->infos);
    } else {
      // Owned, preallocated samples: empty the sequences so that the next take() fills
      // them again (their buffers stay allocated).
      s->net_data.length(0);
      s->infos.length(0);
    }
    s->held = false;
  }

  Expected<fdds::Topic*> GetTopic(const std::string& name, fdds::TypeSupport& type) {
    auto it = topics_.find(name);
    if (it != topics_.end()) return it->second;
    fdds::Topic* t =
        participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
    if (t == nullptr) return Status::Unavailable("collective: Fast DDS refused topic " + name);
    topics_[name] = t;
    return t;
  }

  Expected<fdds::DataWriter*> MakeWriter(const std::string& name) {
    WLA3_ASSIGN_OR_RETURN(fdds::Topic * topic, GetTopic(name, shm_ ? chunk_type_ : net_type_));
    const fdds::DataWriterQos q = ChunkWriterQos(o_.depth, shm_);
    fdds::DataWriter* w = publisher_->create_datawriter(topic, q);
    if (w == nullptr)
      return Status::Unavailable("collective: Fast DDS refused a writer on " + name);
    return w;
  }

  Expected<std::unique_ptr<Stream>> MakeReader(const std::string& name) {
    WLA3_ASSIGN_OR_RETURN(fdds::Topic * topic, GetTopic(name, shm_ ? chunk_type_ : net_type_));
    const fdds::DataReaderQos q = ChunkReaderQos(o_.depth, shm_);
    auto s = std::make_unique<Stream>();
    s->reader = subscriber_->create_datareader(topic, q);
    if (s->reader == nullptr)
      return Status::Unavailable("collective: Fast DDS refused a reader on " + name);
    if (!shm_) {
      // One owned sample with full capacity: take() deserialises into it, no allocation.
      s->net_data.length(1);
      s->net_data[0].data().reserve(o_.chunk_floats);
      s->net_data.length(0);
      // take() into owned buffers needs equal maxima for data and infos.
      s->infos.length(1);
      s->infos.length(0);
    }
    return s;
  }

  DdsTransportOptions o_;
  const uint64_t host_;
  const int64_t spin_ns_ = 20000;
  std::string prefix_;
  bool shm_ = true;
  int own_id_ = -1;  // the id of the participant this transport made, if it made one
  fdds::DomainParticipant* participant_ = nullptr;
  bool own_participant_ = false;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  fdds::TypeSupport chunk_type_, net_type_, presence_type_;
  std::map<std::string, fdds::Topic*> topics_;
  fdds::DataWriter* out_all_ = nullptr;
  std::map<uint16_t, fdds::DataWriter*> out_direct_;
  std::map<uint16_t, std::unique_ptr<Stream>> in_all_, in_direct_;
  msg::NetChunk net_sample_;
  fdds::DataWriter* presence_writer_ = nullptr;
  fdds::DataReader* presence_reader_ = nullptr;
  std::mutex presence_mu_;
  PresenceSeq presence_in_;
  fdds::SampleInfoSeq presence_infos_;
  std::map<uint16_t, std::pair<Presence, int64_t>> presences_;
  mutable std::mutex stats_mu_;
  TransportStats stats_;
};

}  // namespace

Expected<std::unique_ptr<Transport>> CreateDdsTransport(const DdsTransportOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  auto t = std::make_unique<DdsTransport>(options);
  WLA3_RETURN_IF_ERROR(t->Init());
  return std::unique_ptr<Transport>(std::move(t));
}

}  // namespace wla3::collective
