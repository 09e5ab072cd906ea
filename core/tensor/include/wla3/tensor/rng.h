// Rng: a small, fast, seedable random number generator (xoshiro256**) whose whole
// state is four 64-bit words, so that checkpoints can save and restore it exactly.
// Sequences are identical on every machine and build.
//
// Thread-safety: one Rng per thread; it is a plain value.
#pragma once

#include <array>
#include <cstdint>

namespace wla3::tensor {

class Rng {
 public:
  explicit Rng(uint64_t seed = 0);
  uint64_t NextU64();
  // Uniform in [0, 1) with 24 random bits.
  float Uniform();
  // Standard normal (Box-Muller on two uniforms; no cached second value, so the state
  // alone determines the sequence).
  float Normal();

  using State = std::array<uint64_t, 4>;
  const State& state() const { return s_; }
  void set_state(const State& state) { s_ = state; }

 private:
  State s_;
};

// A stateless hash of (seed, index) to 64 random bits (splitmix64 finaliser). Used for
// per-element random draws that must not depend on the order or thread computing them.
uint64_t HashCounter(uint64_t seed, uint64_t index);
// Uniform in [0, 1) from HashCounter.
float CounterUniform(uint64_t seed, uint64_t index);

}  // namespace wla3::tensor
