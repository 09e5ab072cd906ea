// The GPM as a Policy, served from its checkpoint alone: cameras, frame size, vocabulary
// and normalisation statistics all come from the file, and robots may send any camera
// size within kMinCameraSize..kMaxCameraSize (frames are resized to the model's). Wraps
// models::gpm::GpmPolicy (wla3/models/gpm/inference.h), which integrates the LARA flow
// field with N Euler steps from seeded noise and returns the joint [latent ; robot]
// chunk in native units. A real-time-chunking guide (rtc.h) is applied inside that
// integration (InferenceOptions::rtc: guided inpainting), so Infer reports it as
// applied and the engine does not blend the finished chunk.
//
// Threads: Infer sets the compute core's intra-op thread count of its calling thread to
// `threads` (tensor::SetNumThreads) before each chunk.
#pragma once

#include <memory>
#include <string>

#include "wla3/policy/policy.h"

namespace wla3::policy {

struct GpmPolicyOptions {
  std::string checkpoint;  // REQUIRED: a gpm_post or gpm_mid checkpoint
  std::string embodiment = "agibot_g1";
  int flow_steps = 10;  // REQUIRES: 1..1000. Default: 10
  double fps = 30;
  // Intra-op threads of the compute core for inference. At the GPM's sizes one thread
  // is fastest on a shared host: every op of a 2-thread team waits for both threads, and
  // a thread descheduled by another process stalls each of the ~1000 ops of a chunk
  // (docs/benchmarks.md "policy"). REQUIRES: 1..256. Default: 1
  int threads = 1;
  // RTC's largest guidance gain (beta, InferenceOptions::rtc). REQUIRES: (0, 100].
  // Default: 5
  float rtc_max_guidance = 5.0f;
  // Scale of the flow's initial noise (InferenceOptions::noise_scale): 1 as trained,
  // below 1 nearer the flow's mode, 0 deterministic. REQUIRES: [0, 2]. Default: 1
  float noise_scale = 1.0f;
  Status Validate() const;
};

// Errors: NotFound / Corruption (the file), FailedPrecondition (a checkpoint of another
// kind, with the kind found), InvalidArgument (options, an embodiment the checkpoint or
// the service does not serve).
Expected<std::unique_ptr<Policy>> LoadGpmPolicy(const GpmPolicyOptions& options);

// SHA-256 of a file, lower-case hex. Errors: IoError.
Expected<std::string> FileSha256(const std::string& path);

}  // namespace wla3::policy
