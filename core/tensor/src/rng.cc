#include "wla3/tensor/rng.h"

#include <cmath>

namespace wla3::tensor {
namespace {
uint64_t SplitMix(uint64_t& x) {
  uint64_t z = (x += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}
uint64_t Rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
}  // namespace

Rng::Rng(uint64_t seed) {
  uint64_t x = seed;
  for (auto& w : s_) w = SplitMix(x);
}

uint64_t Rng::NextU64() {
  const uint64_t result = Rotl(s_[1] * 5, 7) * 9;
  const uint64_t t = s_[1] << 17;
  s_[2] ^= s_[0];
  s_[3] ^= s_[1];
  s_[1] ^= s_[2];
  s_[0] ^= s_[3];
  s_[2] ^= t;
  s_[3] = Rotl(s_[3], 45);
  return result;
}

float Rng::Uniform() { return float(NextU64() >> 40) * (1.0f / 16777216.0f); }

float Rng::Normal() {
  // 1 - u is in (0, 1], so the log is finite.
  const double u1 = 1.0 - double(NextU64() >> 11) * (1.0 / 9007199254740992.0);
  const double u2 = double(NextU64() >> 11) * (1.0 / 9007199254740992.0);
  return float(std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2));
}

uint64_t HashCounter(uint64_t seed, uint64_t index) {
  uint64_t x = seed ^ (index * 0xd1b54a32d192ed03ull);
  SplitMix(x);
  return SplitMix(x);
}

float CounterUniform(uint64_t seed, uint64_t index) {
  return float(HashCounter(seed, index) >> 40) * (1.0f / 16777216.0f);
}

}  // namespace wla3::tensor
