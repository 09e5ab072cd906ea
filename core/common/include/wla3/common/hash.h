// Hashes. Hash64 is a fast non-cryptographic hash for checksums and parameter
// comparisons (stable across runs and machines of the same endianness).
// Sha256Hex is for content addressing (artifacts).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace wla3 {

uint64_t Hash64(const void* data, size_t size, uint64_t seed = 0);
inline uint64_t Hash64(std::string_view s, uint64_t seed = 0) {
  return Hash64(s.data(), s.size(), seed);
}
// 16 lower-case hex digits.
std::string Hex64(uint64_t v);

// Incremental SHA-256 (FIPS 180-4).
class Sha256 {
 public:
  Sha256();
  void Update(const void* data, size_t size);
  // Lower-case hex digest; the object must not be updated afterwards.
  std::string FinishHex();

 private:
  void Block(const uint8_t* p);
  uint32_t h_[8];
  uint8_t buf_[64];
  size_t buf_len_ = 0;
  uint64_t total_ = 0;
};

std::string Sha256Hex(std::string_view data);

}  // namespace wla3
