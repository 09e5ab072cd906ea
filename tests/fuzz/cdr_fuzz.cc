// Fuzz target: deserialising every IDL type (idl/*.idl, idl/ros2/*.idl) from raw CDR
// bytes, as Fast DDS does for each sample a reader receives from any participant on the
// domain, through the wrapper wla3 registers every type with (dds::CheckedType). The
// first byte picks the type; the rest is the serialized payload (encapsulation header
// included). Any input must deserialize or be refused; an exception, a crash or a
// sanitizer report is a bug. A sample that deserializes is serialized again.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "cdr_records.h"
#include "fuzz_files.h"
#include "wla3_idl/collectivePubSubTypes.h"
#include "wla3_idl/controlPubSubTypes.h"
#include "wla3_idl/policyPubSubTypes.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace {

template <typename PubSub>
void RoundTrip(const uint8_t* data, size_t size) {
  typename PubSub::type sample;
  if (!wla3::fuzz::DecodeCdr<PubSub>(data, size, &sample)) return;
  PubSub type;
  // Re-serialising what was accepted must fit the type's own bound, or be refused.
  eprosima::fastrtps::rtps::SerializedPayload_t out(type.getSerializedSizeProvider(&sample)());
  (void)type.serialize(&sample, &out);
}

// A default sample of the type, serialized: a seed for the mutations.
template <typename PubSub>
std::vector<uint8_t> Seed() {
  PubSub type;
  typename PubSub::type sample;
  eprosima::fastrtps::rtps::SerializedPayload_t out(type.getSerializedSizeProvider(&sample)());
  if (!type.serialize(&sample, &out)) __builtin_trap();
  return std::vector<uint8_t>(out.data, out.data + out.length);
}

struct Type {
  void (*round_trip)(const uint8_t*, size_t);
  std::vector<uint8_t> (*seed)();
};
template <typename PubSub>
constexpr Type Of() {
  return {RoundTrip<PubSub>, Seed<PubSub>};
}

constexpr Type kTypes[] = {
    Of<wla3::collective::msg::ChunkPubSubType>(),
    Of<wla3::collective::msg::NetChunkPubSubType>(),
    Of<wla3::collective::msg::PresencePubSubType>(),
    Of<wla3::control::WorkerStatusPubSubType>(),
    Of<wla3::control::AssignmentPubSubType>(),
    Of<wla3::control::AttemptReportPubSubType>(),
    Of<wla3::control::JobStatePubSubType>(),
    Of<wla3::control::ControlRequestPubSubType>(),
    Of<wla3::control::ControlReplyPubSubType>(),
    Of<wla3::control::EchoRequestPubSubType>(),
    Of<wla3::control::EchoReplyPubSubType>(),
    Of<wla3_msgs::msg::PolicyRobotStatusPubSubType>(),
    Of<wla3_msgs::msg::PolicyStatusPubSubType>(),
    Of<wla3_msgs::msg::ChunkTimingPubSubType>(),
    Of<wla3_msgs::msg::TimePubSubType>(),
    Of<wla3_msgs::msg::ImagePubSubType>(),
    Of<wla3_msgs::msg::ObservationPubSubType>(),
    Of<wla3_msgs::msg::ActionChunkPubSubType>(),
    Of<wla3_msgs::msg::EpisodeResultPubSubType>(),
};

constexpr size_t kNumTypes = sizeof kTypes / sizeof kTypes[0];

}  // namespace

// With WLA3_FUZZ_SEEDS set (tests/fuzz/run sets it), writes one serialized default
// sample of each type there, behind the byte that picks it.
extern "C" int LLVMFuzzerInitialize(int*, char***) {
  const char* dir = wla3::fuzz::SeedDir();
  if (!dir) return 0;
  for (size_t i = 0; i < kNumTypes; ++i) {
    std::vector<uint8_t> bytes = kTypes[i].seed();
    bytes.insert(bytes.begin(), static_cast<uint8_t>(i));
    std::ofstream(std::string(dir) + "/type-" + std::to_string(i), std::ios::binary)
        .write(reinterpret_cast<const char*>(bytes.data()),
               static_cast<std::streamsize>(bytes.size()));
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  kTypes[data[0] % kNumTypes].round_trip(data + 1, size - 1);
  return 0;
}
