// The scene of one episode: where every object, light and texture is, drawn
// reproducibly from (task, setting, family, seed), and the MJCF model built from it.
//
// Frame: the robot base is at the origin, +x points away from the robot over the table,
// +y to the robot's left, +z up. Lengths in metres, angles in radians.
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "wla3/common/status.h"
#include "wla3/g1sim/task.h"

namespace wla3::g1sim {

using Vec3 = std::array<double, 3>;

// Fixed geometry of the room (shared by the builder, the expert and the success checks).
struct Geometry {
  static constexpr double kTableTop = 0.75;  // table surface height
  static constexpr double kTableXMin = 0.22, kTableXMax = 0.95;
  static constexpr double kTableHalfY = 0.62;
  static constexpr double kShelfHeight = 0.12;  // shelf board top above the table
  static constexpr double kShelfHalfX = 0.08, kShelfHalfY = 0.18;
  static constexpr double kBinHalf = 0.085;        // inner half width of the bin
  static constexpr double kBinWall = 0.12;         // bin wall height
  static constexpr double kRackSlotWidth = 0.075;  // bookshelf slot between dividers
  static constexpr double kRackDividerHeight = 0.09;
  static constexpr double kRackHalfX = 0.09;
  static constexpr int kRackSlots = 3;
  static constexpr double kUpperArm = 0.34, kForearm = 0.32;
  static constexpr double kShoulderX = 0.05, kShoulderY = 0.22, kShoulderZ = 1.10;
};

// Everything that varies between episodes. Pure data: MakeScene fills it from a seed,
// BuildMjcf turns it into a model, and the expert and success checks read it.
struct SceneSpec {
  Task task = Task::kEraser;
  Setting setting = Setting::kStandard;
  Family family = Family::kG1;
  uint64_t seed = 0;
  Arm arm = Arm::kLeft;  // the arm that does the task

  // The task object: a box of half sizes `object_half` (the gripper closes along its
  // local y), or a sphere of radius object_half[0] for trash.
  std::string object_name;
  Vec3 object_half{};
  bool object_sphere = false;
  Vec3 object_rgb{};
  Vec3 object_pos{};  // centre at rest on the table
  double object_yaw = 0;

  // Layout. `mirrored` puts the bookshelf on the right and the bin on the left.
  bool mirrored = false;
  Vec3 shelf_pos{};   // centre of the shelf board's top surface
  Vec3 rack_pos{};    // bookshelf base centre (on the table)
  Vec3 bin_pos{};     // bin floor centre (on the table)
  int rack_slot = 1;  // the slot the book goes into, 0..kRackSlots-1
  Vec3 target_pos{};  // where the expert puts the object's centre
  double target_yaw = 0;

  // Robot posture that is not commanded by actions (recorded as extra state).
  double lift = 0.05;     // prismatic lift, m
  double head_yaw = 0.0;  // rad
  double head_pitch = 0.85;

  // Lighting and appearance.
  Vec3 light_dir{0.3, 0.2, -1.0};
  Vec3 light_diffuse{0.7, 0.7, 0.7};
  Vec3 ambient{0.25, 0.25, 0.25};
  std::string cloth_builtin = "checker";  // MuJoCo builtin texture
  std::string cloth_mark = "none";
  Vec3 cloth_rgb1{0.8, 0.78, 0.7}, cloth_rgb2{0.7, 0.68, 0.6};
  double cloth_repeat = 4;
  double cloth_random = 0;

  // A y coordinate on the side of `arm` (+1 left, -1 right).
  double Side() const { return arm == Arm::kLeft ? 1.0 : -1.0; }
};

// Draws the scene of one episode. Every random choice comes from `seed` (and the task,
// setting and family), so the same arguments always give the same scene.
SceneSpec MakeScene(Task task, Setting setting, Family family, uint64_t seed);

struct ModelOptions {
  int render_width = 64;  // offscreen buffer size; Default: 64
  int render_height = 64;
  double timestep = 1.0 / 600.0;  // physics step, s; Default: 1/600 (20 per control step)
  Status Validate() const;
};

// A fixed third-person camera of every scene, in front of the table, for rollout videos
// (rollout_video.h). The policy never sees it: observations come from CameraNames().
inline constexpr const char* kOverviewCamera = "overview";

// The MJCF text of the scene: G1 robot, room, table, shelf, bookshelf, bin, the task
// object, lights and textures, and the cameras (the robot's and kOverviewCamera).
std::string BuildMjcf(const SceneSpec& scene, const ModelOptions& options);

}  // namespace wla3::g1sim
