// The probe's split of episodes by scene seed (docs/wlam.md, "Probe protocol"): one rule,
// read by the probe stage and by WLAM pre-training when it holds the test episodes out.
//
//   test:       seed % mod == mod - 1
//   validation: seed % mod == mod - 2 (design choices are read here, never on test)
//   train:      every other seed
//
// Frames of one episode are never split. REQUIRES: mod >= 2 (with mod == 2 there is no
// validation split: seed % 2 == 0 is training).
#pragma once

#include <cstdint>

namespace wla3::stages {

enum class ProbeSplit { kTrain, kValidation, kTest };

inline ProbeSplit ProbeSplitOf(int64_t seed, int mod) {
  const int64_t r = seed % mod;
  if (r == mod - 1) return ProbeSplit::kTest;
  if (mod > 2 && r == mod - 2) return ProbeSplit::kValidation;
  return ProbeSplit::kTrain;
}

// How a probe scored on `scored` (kTest or kValidation) reads an episode of this seed.
// Scored on test, the validation episodes train like the rest; scored on validation, the
// test episodes are not read at all.
enum class ProbeUse { kTrain, kScore, kSkip };

inline ProbeUse ProbeUseOf(int64_t seed, int mod, ProbeSplit scored) {
  const ProbeSplit split = ProbeSplitOf(seed, mod);
  if (split == scored) return ProbeUse::kScore;
  if (split == ProbeSplit::kTest) return ProbeUse::kSkip;
  return ProbeUse::kTrain;
}

}  // namespace wla3::stages
