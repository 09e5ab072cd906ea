// Typed DDS writers and readers over a Participant.
//
// PubSubT is a fastddsgen-generated PubSubType (e.g. wla3_idl::JobStatePubSubType);
// its sample type is PubSubT::type.
//
//   TopicQos qos{.reliable = true, .transient_local = true, .history_depth = 1};
//   WLA3_ASSIGN_OR_RETURN(auto writer, Writer<JobStatePubSubType>::Create(*p, "wla3/job_state",
//   qos)); WLA3_RETURN_IF_ERROR(writer->Write(state));
//
//   auto reader = Reader<JobStatePubSubType>::Create(*p, "wla3/job_state", qos,
//       [](const JobState& s, const SampleMeta& m) { ... });   // runs on a DDS thread
//
// Thread-safety: Write() may be called from any thread. Reader callbacks run on Fast
// DDS's listener thread, one at a time per reader; they must not block for long.
// Destroying a Reader waits for a callback in progress to return.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <utility>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/DataWriterListener.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include "wla3/common/clock.h"
#include "wla3/common/status.h"
#include "wla3/dds/checked_type.h"
#include "wla3/dds/participant.h"
#include "wla3/dds/topic_qos.h"

namespace wla3::dds {

// Where a sample came from.
struct SampleMeta {
  std::string writer_guid;  // 32 hex digits: the writing DataWriter's GUID
  int64_t source_timestamp_ns = 0;
};

// Liveliness and matching events of a reader's remote writers.
struct ReaderEvents {
  // A writer whose liveliness lease ran out (process killed, cable cut) or that was
  // deleted. Lease expiry needs TopicQos::liveliness_lease_ms to be set.
  std::function<void(const std::string& writer_guid)> on_writer_lost;
  // A writer became alive (first sample or recovered lease).
  std::function<void(const std::string& writer_guid)> on_writer_alive;
};

// The hex GUID of an instance handle (writer or publication handle).
std::string HandleToHex(const eprosima::fastrtps::rtps::InstanceHandle_t& handle);

// Turns a Fast DDS return code into a Status ("what" names the operation).
Status FromReturnCode(const eprosima::fastrtps::types::ReturnCode_t& rc, const std::string& what);

namespace internal {
eprosima::fastdds::dds::DataWriterQos MakeWriterQos(eprosima::fastdds::dds::Publisher* pub,
                                                    const TopicQos& qos);
eprosima::fastdds::dds::DataReaderQos MakeReaderQos(eprosima::fastdds::dds::Subscriber* sub,
                                                    const TopicQos& qos);
bool WaitForAcknowledgments(eprosima::fastdds::dds::DataWriter* writer, Deadline deadline);
// InvalidArgument unless 0 <= qos.max_sample_bytes < 2^31.
Status CheckSampleBound(const std::string& topic_name, const TopicQos& qos);
}  // namespace internal

template <typename PubSubT>
class Writer : private eprosima::fastdds::dds::DataWriterListener {
 public:
  using Sample = typename PubSubT::type;

  static Expected<std::unique_ptr<Writer>> Create(Participant& participant,
                                                  const std::string& topic_name,
                                                  const TopicQos& qos) {
    WLA3_RETURN_IF_ERROR(internal::CheckSampleBound(topic_name, qos));
    WLA3_ASSIGN_OR_RETURN(
        auto* topic,
        participant.GetTopic(
            topic_name, new CheckedType<PubSubT>(static_cast<uint32_t>(qos.max_sample_bytes))));
    std::unique_ptr<Writer> w(new Writer(participant, topic_name, qos.max_sample_bytes));
    w->writer_ = participant.publisher()->create_datawriter(
        topic, internal::MakeWriterQos(participant.publisher(), qos), w.get(),
        eprosima::fastdds::dds::StatusMask::publication_matched());
    if (w->writer_ == nullptr)
      return Status::Unavailable("cannot create a DDS writer on topic '" + topic_name + "'");
    return w;
  }

  ~Writer() override {
    if (writer_ != nullptr) {
      writer_->set_listener(nullptr);
      participant_.publisher()->delete_datawriter(writer_);
    }
  }

  // Timeout when a reliable history stays full for TopicQos::max_blocking_ms.
  // (The two-argument write() is used on purpose: Fast DDS 2.9's one-argument
  // overload returns bool, which silently converts to RETCODE_ERROR on success.)
  // A sample larger than the topic's TopicQos::max_sample_bytes is refused here with
  // InvalidArgument naming both sizes (its readers would drop it).
  Status Write(const Sample& sample) {
    if (max_sample_bytes_ > 0) {
      const int64_t bytes =
          static_cast<int64_t>(type_.getSerializedSizeProvider(const_cast<Sample*>(&sample))());
      if (bytes > max_sample_bytes_)
        return Status::InvalidArgument(
            "a sample of " + std::to_string(bytes) + " bytes on topic '" + topic_name_ +
            "' is larger than its bound of " + std::to_string(max_sample_bytes_) +
            " bytes (TopicQos::max_sample_bytes)");
    }
    return FromReturnCode(
        writer_->write(const_cast<Sample*>(&sample), eprosima::fastdds::dds::HANDLE_NIL), "write");
  }

  // Keyed topics: the instance of `sample`'s key is gone (readers see it disposed).
  Status Dispose(const Sample& sample) {
    return FromReturnCode(writer_->dispose(const_cast<Sample*>(&sample),
                                           eprosima::fastrtps::rtps::c_InstanceHandle_Unknown),
                          "dispose");
  }

  int matched_readers() const { return matched_.load(); }

  // Waits until at least `n` readers are matched. False when the deadline passed.
  bool WaitForReaders(int n, Deadline deadline) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_until(lock, deadline.at(), [&] { return matched_.load() >= n; });
  }

  // Waits until every matched reliable reader has acknowledged every sample written so
  // far; true at once when none is matched. False when the deadline passed first. A
  // writer deleted with unacknowledged samples loses them, so a process whose last
  // samples must arrive (a final report, the last chunks) waits here before it leaves.
  bool WaitForAcknowledgments(Deadline deadline) {
    return internal::WaitForAcknowledgments(writer_, deadline);
  }

  eprosima::fastdds::dds::DataWriter* raw() const { return writer_; }

 private:
  Writer(Participant& p, std::string topic_name, int64_t max_sample_bytes)
      : participant_(p), topic_name_(std::move(topic_name)), max_sample_bytes_(max_sample_bytes) {}

  void on_publication_matched(eprosima::fastdds::dds::DataWriter*,
                              const eprosima::fastdds::dds::PublicationMatchedStatus& s) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      matched_.store(s.current_count);
    }
    cv_.notify_all();
  }

  Participant& participant_;
  std::string topic_name_;
  int64_t max_sample_bytes_;
  PubSubT type_;  // sizes samples for the bound check
  eprosima::fastdds::dds::DataWriter* writer_ = nullptr;
  std::atomic<int> matched_{0};
  std::mutex mu_;
  std::condition_variable cv_;
};

template <typename PubSubT>
class Reader : private eprosima::fastdds::dds::DataReaderListener {
 public:
  using Sample = typename PubSubT::type;
  using Callback = std::function<void(const Sample&, const SampleMeta&)>;

  // With a callback, every valid sample is taken and handed to it on the listener
  // thread. Without one, samples wait in the reader's history for Take()/TakeWait().
  static Expected<std::unique_ptr<Reader>> Create(Participant& participant,
                                                  const std::string& topic_name,
                                                  const TopicQos& qos, Callback on_sample = {},
                                                  ReaderEvents events = {}) {
    WLA3_RETURN_IF_ERROR(internal::CheckSampleBound(topic_name, qos));
    WLA3_ASSIGN_OR_RETURN(
        auto* topic,
        participant.GetTopic(
            topic_name, new CheckedType<PubSubT>(static_cast<uint32_t>(qos.max_sample_bytes))));
    std::unique_ptr<Reader> r(new Reader(participant, std::move(on_sample), std::move(events)));
    r->reader_ = participant.subscriber()->create_datareader(
        topic, internal::MakeReaderQos(participant.subscriber(), qos), r.get(),
        eprosima::fastdds::dds::StatusMask::data_available()
            << eprosima::fastdds::dds::StatusMask::subscription_matched()
            << eprosima::fastdds::dds::StatusMask::liveliness_changed());
    if (r->reader_ == nullptr)
      return Status::Unavailable("cannot create a DDS reader on topic '" + topic_name + "'");
    return r;
  }

  ~Reader() override {
    if (reader_ != nullptr) {
      reader_->set_listener(nullptr);
      participant_.subscriber()->delete_datareader(reader_);
    }
  }

  // Takes the oldest valid sample, if any. Only for readers made without a callback.
  bool Take(Sample* out, SampleMeta* meta = nullptr) {
    eprosima::fastdds::dds::SampleInfo info;
    while (reader_->take_next_sample(out, &info) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      if (meta != nullptr) FillMeta(info, meta);
      return true;
    }
    return false;
  }

  // Take(), waiting up to the deadline for a sample to arrive.
  bool TakeWait(Sample* out, Deadline deadline, SampleMeta* meta = nullptr) {
    for (;;) {
      if (Take(out, meta)) return true;
      std::unique_lock<std::mutex> lock(mu_);
      if (deadline.Expired()) return false;
      cv_.wait_until(lock, deadline.at(), [&] { return data_seq_ != seen_seq_; });
      seen_seq_ = data_seq_;
    }
  }

  int matched_writers() const { return matched_.load(); }

  bool WaitForWriters(int n, Deadline deadline) {
    std::unique_lock<std::mutex> lock(mu_);
    return cv_.wait_until(lock, deadline.at(), [&] { return matched_.load() >= n; });
  }

  eprosima::fastdds::dds::DataReader* raw() const { return reader_; }

 private:
  Reader(Participant& p, Callback cb, ReaderEvents events)
      : participant_(p), on_sample_(std::move(cb)), events_(std::move(events)) {}

  static void FillMeta(const eprosima::fastdds::dds::SampleInfo& info, SampleMeta* meta) {
    meta->writer_guid = HandleToHex(info.publication_handle);
    meta->source_timestamp_ns = info.source_timestamp.to_ns();
  }

  void on_data_available(eprosima::fastdds::dds::DataReader* reader) override {
    if (!on_sample_) {
      {
        std::lock_guard<std::mutex> lock(mu_);
        ++data_seq_;
      }
      cv_.notify_all();
      return;
    }
    eprosima::fastdds::dds::SampleInfo info;
    SampleMeta meta;
    while (reader->take_next_sample(&scratch_, &info) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      FillMeta(info, &meta);
      on_sample_(scratch_, meta);
    }
  }

  void on_subscription_matched(
      eprosima::fastdds::dds::DataReader*,
      const eprosima::fastdds::dds::SubscriptionMatchedStatus& s) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      matched_.store(s.current_count);
    }
    cv_.notify_all();
  }

  void on_liveliness_changed(eprosima::fastdds::dds::DataReader*,
                             const eprosima::fastdds::dds::LivelinessChangedStatus& s) override {
    const std::string guid = HandleToHex(s.last_publication_handle);
    // A killed writer moves from alive to not-alive when its lease runs out; a deleted
    // one just stops being alive. Both are a lost writer.
    if (s.alive_count_change < 0 && events_.on_writer_lost) events_.on_writer_lost(guid);
    if (s.alive_count_change > 0 && events_.on_writer_alive) events_.on_writer_alive(guid);
  }

  Participant& participant_;
  Callback on_sample_;
  ReaderEvents events_;
  eprosima::fastdds::dds::DataReader* reader_ = nullptr;
  Sample scratch_;
  std::atomic<int> matched_{0};
  std::mutex mu_;
  std::condition_variable cv_;
  uint64_t data_seq_ = 0;
  uint64_t seen_seq_ = 0;
};

}  // namespace wla3::dds
