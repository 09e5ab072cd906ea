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
#pragma once

#include <exception>

#include <fastdds/rtps/common/SerializedPayload.h>

namespace wla3::dds {

template <typename PubSubT>
class CheckedType : public PubSubT {
 public:
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    try {
      return PubSubT::deserialize(payload, data);
    } catch (const std::exception&) {
      // fastcdr's errors (eprosima::fastcdr::exception::Exception), and std::bad_alloc
      // or std::length_error from a hostile sequence or string length.
      return false;
    }
  }
};

}  // namespace wla3::dds
