// The GPM as a Policy: wraps models::gpm::GpmPolicy (wla3/models/gpm/inference.h), which
// integrates the LARA flow field with N Euler steps from seeded noise and returns the
// joint [latent ; robot] chunk in native units. Real-time chunking is applied by the
// engine to the finished chunk (rtc.h BlendGuide), because the inference API does not
// expose its integration loop.
#pragma once

#include <memory>
#include <string>

#include "wla3/policy/policy.h"

namespace wla3::policy {

struct GpmPolicyOptions {
  std::string checkpoint;  // REQUIRED: a gpm_post or gpm_mid checkpoint
  std::string embodiment = "agibot_g1";
  int flow_steps = 10;  // REQUIRES: 1..1000. Default: 10
  // Camera width and height the robot must send (the recorded size; the model resizes to
  // its own input size inside). Default: 64, the G1 simulator's.
  int image_size = 64;
  double fps = 30;
  Status Validate() const;
};

// Errors: NotFound / Corruption (the file), FailedPrecondition (a checkpoint of another
// kind, with the kind found), InvalidArgument (options, an embodiment the checkpoint or
// the service does not serve).
Expected<std::unique_ptr<Policy>> LoadGpmPolicy(const GpmPolicyOptions& options);

// SHA-256 of a file, lower-case hex. Errors: IoError.
Expected<std::string> FileSha256(const std::string& path);

}  // namespace wla3::policy
