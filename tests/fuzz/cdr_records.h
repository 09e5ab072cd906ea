// What the fuzz targets that feed decoded DDS samples to receive paths share: decoding
// one sample from raw CDR bytes as a reader does, and the input format of a sequence of
// samples, records of [kind: 1 byte][length: 2 bytes, little-endian][length bytes].
//
//   fuzz::ForEachRecord(data, size, [&](uint8_t kind, const uint8_t* p, size_t n) {
//     Msg m;
//     if (fuzz::DecodeCdr<MsgPubSubType>(p, n, &m)) Handle(m);
//   });
//   std::vector<uint8_t> seed;
//   fuzz::AppendRecord<MsgPubSubType>(&seed, kMsg, sample);   // in LLVMFuzzerInitialize
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "wla3/dds/checked_type.h"

namespace wla3::fuzz {

// Deserialises a sample of PubSub's type from `size` bytes (encapsulation header
// included) through dds::CheckedType, as every wla3 reader does; false when refused.
template <typename PubSub>
bool DecodeCdr(const uint8_t* data, size_t size, typename PubSub::type* out) {
  dds::CheckedType<PubSub> type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(size));
  if (size) std::memcpy(payload.data, data, size);
  payload.length = static_cast<uint32_t>(size);
  return type.deserialize(&payload, out);
}

// Calls fn(kind, bytes, length) for each record of the input; a last record shorter than
// its length gets what is left.
template <typename Fn>
void ForEachRecord(const uint8_t* data, size_t size, Fn&& fn) {
  for (size_t at = 0; at + 3 <= size;) {
    const size_t len =
        std::min<size_t>(size - at - 3, size_t(data[at + 1]) | size_t(data[at + 2]) << 8);
    fn(data[at], data + at + 3, len);
    at += 3 + len;
  }
}

// Appends a record of `bytes`.
inline void AppendRawRecord(std::vector<uint8_t>* out, uint8_t kind, const uint8_t* bytes,
                            size_t n) {
  if (n > 0xffff) __builtin_trap();
  out->push_back(kind);
  out->push_back(uint8_t(n & 0xff));
  out->push_back(uint8_t(n >> 8));
  out->insert(out->end(), bytes, bytes + n);
}
inline void AppendRawRecord(std::vector<uint8_t>* out, uint8_t kind, const std::string& bytes) {
  AppendRawRecord(out, kind, reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
}

// Appends a record of `sample` serialized (a seed).
template <typename PubSub>
void AppendRecord(std::vector<uint8_t>* out, uint8_t kind, typename PubSub::type sample) {
  PubSub type;
  eprosima::fastrtps::rtps::SerializedPayload_t p(type.getSerializedSizeProvider(&sample)());
  if (!type.serialize(&sample, &p)) __builtin_trap();
  AppendRawRecord(out, kind, p.data, p.length);
}

// Writes a seed file `dir`/`name`.
inline void WriteSeed(const std::string& dir, const std::string& name,
                      const std::vector<uint8_t>& bytes) {
  std::ofstream(dir + "/" + name, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
}

}  // namespace wla3::fuzz
