// A rollout video of one closed-loop episode, for people deciding whether a policy does
// the task (eval reports, the dashboard, `wla3-g1sim run --video`).
//
// Each frame is one control step: the scene's third-person kOverviewCamera on the left,
// and on the right what the policy saw from its head camera, at the policy's camera size
// enlarged without smoothing to the frame's height, with a caption line. H.264 MP4
// (video.h), so a browser plays it. Rendering a video never touches the simulation, and
// the robot's own observations render the same pixels with or without it (a unit test
// holds that), so a recorded episode is the episode that would have run.
#pragma once

#include <memory>
#include <string>

#include "wla3/common/status.h"
#include "wla3/g1sim/renderer.h"
#include "wla3/g1sim/sim.h"
#include "wla3/g1sim/video.h"

namespace wla3::g1sim {

struct RolloutVideoOptions {
  int overview_width = 320;  // Default: 320
  int height = 240;          // frame height; Default: 240. REQUIRES: even
  int head_pixels = 64;      // the head camera as the policy receives it; Default: 64
  double fps = 30;           // the control rate: one frame per step. Default: 30
  Status Validate() const;
  // The frame is overview_width + height wide (the head view is square).
  int FrameWidth() const { return overview_width + height; }
};

// The model's offscreen buffer a Sim needs for videos of these options and observations
// of `observation` (ModelOptions render size): the larger of each side.
ModelOptions VideoModelOptions(const RolloutVideoOptions& video, const RenderOptions& observation);

class RolloutVideo {
 public:
  // Opens `path` for `sim` (which must outlive the video and have an offscreen buffer of
  // VideoModelOptions). Errors: InvalidArgument (options, a buffer too small), IoError.
  static Expected<std::unique_ptr<RolloutVideo>> Open(const Sim& sim, const std::string& path,
                                                      const RolloutVideoOptions& options);
  ~RolloutVideo();
  // Renders the simulation's current state as the next frame, `caption` drawn on it;
  // `outcome` > 0 tints the caption green (success), < 0 red (failure), 0 white.
  Status AddFrame(const std::string& caption, int outcome = 0);
  // Finishes the file. Returns the frames written.
  int Close();
  const std::string& path() const { return writer_->path(); }

 private:
  RolloutVideo() = default;
  RolloutVideoOptions options_;
  std::unique_ptr<Renderer> overview_, head_;
  std::unique_ptr<H264Writer> writer_;
  CameraFrame overview_frame_, head_frame_;
  std::vector<uint8_t> rgb_;
};

}  // namespace wla3::g1sim
