// CheckedType<PubSubT>: a fastddsgen PubSubType whose deserialize refuses every malformed
// payload (returns false: Fast DDS drops the sample) instead of throwing.
//
// Why: the generated deserialize catches only fastcdr's NotEnoughMemoryException. Any
// other fastcdr error, such as a boolean byte that is neither 0 nor 1
// (BadParamException), escapes into Fast DDS's read path and terminates the process. So
// one malformed sample from any participant on the domain would kill a coordinator, a
// worker, the policy service or a robot (found by tests/fuzz/cdr_fuzz.cc). Every type
// wla3 registers goes through this wrapper (endpoint.h, the collective transport).
//
//   fdds::TypeSupport support(new CheckedType<msg::ChunkPubSubType>());
//
// With a bound (TopicQos::max_sample_bytes), the type's maximum serialized size is the
// bound, which is the payload size a preallocated reader history accepts, and a longer
// payload is refused here too.
#pragma once

#include <cstdint>
#include <exception>

#include <fastdds/rtps/common/SerializedPayload.h>

namespace wla3::dds {

template <typename PubSubT>
class CheckedType : public PubSubT {
 public:
  // max_bytes: the bound on a serialized sample, encapsulation included; 0: the type's own.
  explicit CheckedType(uint32_t max_bytes = 0) : max_bytes_(max_bytes) {
    if (max_bytes_ > 0) this->m_typeSize = max_bytes_;
  }

  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    if (max_bytes_ > 0 && payload->length > max_bytes_) return false;
    try {
      return PubSubT::deserialize(payload, data);
    } catch (const std::exception&) {
      // fastcdr's errors (eprosima::fastcdr::exception::Exception), and std::bad_alloc
      // or std::length_error from a hostile sequence or string length.
      return false;
    }
  }

 private:
  uint32_t max_bytes_;
};

}  // namespace wla3::dds
