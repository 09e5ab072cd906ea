#include "wla3/dds/endpoint.h"

#include <algorithm>

namespace wla3::dds {
namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

std::string HandleToHex(const eprosima::fastrtps::rtps::InstanceHandle_t& handle) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s;
  s.reserve(32);
  for (int i = 0; i < 16; ++i) {
    s += kDigits[handle.value[i] >> 4];
    s += kDigits[handle.value[i] & 15];
  }
  return s;
}

Status FromReturnCode(const ReturnCode_t& rc, const std::string& what) {
  if (rc == ReturnCode_t::RETCODE_OK) return Status::Ok();
  if (rc == ReturnCode_t::RETCODE_TIMEOUT) return Status::Timeout("DDS " + what + " timed out");
  if (rc == ReturnCode_t::RETCODE_BAD_PARAMETER)
    return Status::InvalidArgument("DDS " + what + ": bad parameter");
  if (rc == ReturnCode_t::RETCODE_OUT_OF_RESOURCES)
    return Status::Unavailable("DDS " + what + ": out of resources (history full?)");
  if (rc == ReturnCode_t::RETCODE_PRECONDITION_NOT_MET)
    return Status::FailedPrecondition("DDS " + what + ": precondition not met");
  return Status::Internal("DDS " + what + " failed with code " + std::to_string(rc()));
}

namespace {
eprosima::fastrtps::Duration_t Millis(int64_t ms) {
  return eprosima::fastrtps::Duration_t(static_cast<int32_t>(ms / 1000),
                                        static_cast<uint32_t>((ms % 1000) * 1000000));
}

template <typename Qos>
void ApplyCommon(const TopicQos& q, Qos* qos) {
  qos->reliability().kind =
      q.reliable ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
  qos->durability().kind =
      q.transient_local ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  if (q.history_depth > 0) {
    qos->history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    qos->history().depth = q.history_depth;
  } else {
    qos->history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  }
  // Fast DDS reads a limit <= 0 as unlimited.
  qos->resource_limits().max_samples = q.max_samples > 0 ? q.max_samples : 0;
  qos->resource_limits().max_instances = q.max_instances > 0 ? q.max_instances : 0;
  // Per instance: the keep-last depth (or, keep-all, the whole bound). Fast DDS requires
  // max_samples >= max_instances * max_samples_per_instance.
  if (q.max_samples > 0)
    qos->resource_limits().max_samples_per_instance =
        q.history_depth > 0 ? std::min(q.history_depth, q.max_samples) : q.max_samples;
  if (q.liveliness_lease_ms > 0) {
    qos->liveliness().kind = fdds::AUTOMATIC_LIVELINESS_QOS;
    qos->liveliness().lease_duration = Millis(q.liveliness_lease_ms);
    // Assert three times per lease so one lost announcement does not kill a writer.
    qos->liveliness().announcement_period =
        Millis(std::max<int64_t>(q.liveliness_lease_ms / 3, 50));
  }
  if (q.deadline_ms > 0) qos->deadline().period = Millis(q.deadline_ms);
}
}  // namespace

namespace internal {
bool WaitForAcknowledgments(fdds::DataWriter* writer, Deadline deadline) {
  const int64_t ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(deadline.Remaining()).count();
  return writer->wait_for_acknowledgments(Millis(ms)) == ReturnCode_t::RETCODE_OK;
}

Status CheckSampleBound(const std::string& topic_name, const TopicQos& q) {
  if (q.max_sample_bytes < 0 || q.max_sample_bytes >= (int64_t{1} << 31))
    return Status::InvalidArgument("topic '" + topic_name + "': max_sample_bytes " +
                                   std::to_string(q.max_sample_bytes) + " is outside 0..2^31-1");
  return Status::Ok();
}

// With a sample bound, the type's size is the bound (CheckedType), and histories must
// not preallocate Fast DDS's default 100 samples of it: a few, grown on demand.
template <typename Qos>
void ApplySampleBound(const TopicQos& q, Qos* qos) {
  if (q.max_sample_bytes <= 0) return;
  const int32_t few = std::max(1, std::min(q.history_depth > 0 ? q.history_depth : 16, 16));
  qos->resource_limits().allocated_samples = few;
}

fdds::DataWriterQos MakeWriterQos(fdds::Publisher* pub, const TopicQos& q) {
  fdds::DataWriterQos qos = pub->get_default_datawriter_qos();
  ApplyCommon(q, &qos);
  ApplySampleBound(q, &qos);
  qos.reliability().max_blocking_time = Millis(q.max_blocking_ms);
  // Samples here are messages, not bulk data: copy them rather than loan shared slots.
  qos.data_sharing().off();
  return qos;
}

fdds::DataReaderQos MakeReaderQos(fdds::Subscriber* sub, const TopicQos& q) {
  fdds::DataReaderQos qos = sub->get_default_datareader_qos();
  ApplyCommon(q, &qos);
  ApplySampleBound(q, &qos);
  // Preallocated payloads of the bound's size cannot grow, so Fast DDS refuses a longer
  // sample as it arrives, before reassembling it (the default mode reallocates to fit).
  if (q.max_sample_bytes > 0)
    qos.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_MEMORY_MODE;
  qos.data_sharing().off();
  return qos;
}
}  // namespace internal

}  // namespace wla3::dds
