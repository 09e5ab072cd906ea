// Headless rendering of the simulator's cameras (OSMesa, software OpenGL).
//
// Cameras: "head" (primary, on the 2-joint head), "hand_left", "hand_right" (wrist
// cameras), and kOverviewCamera (scene.h: third-person, for videos only). RGB is
// row-major top row first, 3 bytes per pixel; depth is metric distance along the
// optical axis in millimetres (uint16, 0 = nothing within range). Which geoms show
// depends on the data family: g1 shows the robot, human shows a human hand and forearm
// in place of the robot, umi shows a hand-held gripper.
//
// One Renderer draws one Sim's model; it owns an OSMesa context that it makes current
// on each call, so use it from one thread at a time.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/g1sim/sim.h"

namespace wla3::g1sim {

// The three camera names in recording order.
const std::vector<std::string>& CameraNames();

struct RenderOptions {
  int width = 64;   // Default: 64
  int height = 64;  // Default: 64
  bool depth = true;
  Status Validate() const;
};

struct CameraFrame {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;        // height*width*3
  std::vector<uint16_t> depth_mm;  // height*width, empty when depth is off
};

class Renderer {
 public:
  // `sim` must outlive the renderer and its model must have an offscreen buffer at
  // least width×height (BuildMjcf sizes it from ModelOptions).
  static Expected<std::unique_ptr<Renderer>> Create(const Sim& sim, const RenderOptions& options);
  ~Renderer();

  // Renders `camera` of the current simulator state for `family` into `out` (buffers
  // are reused). Unknown camera: InvalidArgument listing the valid ones.
  Status Render(std::string_view camera, Family family, CameraFrame* out);

 private:
  struct State;
  explicit Renderer(const Sim& sim, const RenderOptions& options);
  const Sim& sim_;
  RenderOptions options_;
  std::unique_ptr<State> state_;
};

// Writes a PNG contact sheet: one row per entry of `rows`, each row its camera images
// side by side followed by their depth as grey levels; `scale` enlarges each pixel.
Status WriteContactSheet(const std::string& path, const std::vector<std::vector<CameraFrame>>& rows,
                         int scale);

}  // namespace wla3::g1sim
