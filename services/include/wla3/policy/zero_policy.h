// The zero-compute policy: answers every observation with a chunk that holds the robot's
// current state (clamped to the action limits), computing nothing else. It exists to
// measure the policy service's DDS transport overhead with the same loop that serves a
// model (tests/bench/policy); its metadata says "zero-compute" and it is never a model.
#pragma once

#include <memory>

#include "wla3/policy/policy.h"

namespace wla3::policy {

struct ZeroComputeOptions {
  std::string embodiment = "agibot_g1";
  int horizon = 30;  // REQUIRES: 1..30. Default: 30
  double fps = 30;
  Status Validate() const;
};

// Errors: InvalidArgument (options, unknown embodiment).
Expected<std::unique_ptr<Policy>> MakeZeroComputePolicy(const ZeroComputeOptions& options);

}  // namespace wla3::policy
