// The simulated AgiBot G1 on its tabletop: MuJoCo physics behind a small interface
// that speaks the robot's native state and action vectors.
//
// Native action (16): 14 arm joint position targets (left j1..j7, right j1..j7, rad)
// and 2 gripper opening widths (left, right; 0 = closed .. 0.08 m = open), applied for
// one control step (1/30 s by default). Native state (16): the same coordinates
// measured. Lift and head joints are extra state (set by the scene, not commanded).
//
// Grasping: pads collide with objects through friction; in addition a weld between the
// hand and the object turns on only while both finger pads touch the object and the
// fingers are still being driven closed, and turns off as soon as the gripper is
// commanded open. The weld makes carrying reliable under the coarse contact model of
// primitive geoms; it never engages on an open hand or a hand that merely brushes the
// object (see docs/simulator.md).
//
// Not thread-safe; one Sim per thread. Headers here carry no MuJoCo types.
#pragma once

#include <array>
#include <memory>

#include "wla3/catalogue/embodiment.h"
#include "wla3/common/status.h"
#include "wla3/g1sim/scene.h"

namespace wla3::g1sim {

constexpr int kArmJoints = catalogue::kG1ArmJoints;
constexpr int kNativeDim = 16;
constexpr double kGripperOpen = catalogue::kG1GripperMaxWidth;  // fully open width, m
using NativeVector = std::array<double, kNativeDim>;
using Quat = std::array<double, 4>;  // w, x, y, z

struct SimOptions {
  ModelOptions model;
  double control_hz = 30;  // control (action) rate; Default: 30
  Status Validate() const;
};

class Sim {
 public:
  // Builds the model of `scene` and resets it. Fails if the model does not compile.
  static Expected<std::unique_ptr<Sim>> Create(const SceneSpec& scene, const SimOptions& options);
  ~Sim();
  Sim(const Sim&) = delete;
  Sim& operator=(const Sim&) = delete;

  // Back to the home posture with the object at its initial pose; step() becomes 0.
  void Reset();
  // Makes this simulation's state exactly that of `other`: physics, grasp welds and the
  // step count, so both continue identically under the same actions (an expert can take
  // over from a state a policy reached, on a copy, while the original goes on).
  // Errors: InvalidArgument when `other` simulates another scene or a model of another
  // size (built with other options).
  Status CopyStateFrom(const Sim& other);
  // Applies `action` (clamped to the joint and gripper limits) for one control step.
  void Step(const NativeVector& action);

  NativeVector State() const;
  // lift (m), head yaw, head pitch (rad).
  std::array<double, 3> ExtraState() const;
  // The home posture as an action (what Reset() drives to).
  NativeVector HomeAction() const;
  // Limits of each native coordinate (joint ranges, gripper 0..kGripperOpen).
  const NativeVector& Low() const;
  const NativeVector& High() const;

  // Tool centre point (between the finger pads) of one arm, in the world frame.
  void EndPose(Arm arm, Vec3* pos, Quat* quat) const;
  Vec3 ObjectPos() const;
  Quat ObjectQuat() const;
  // True while the grasp weld of `arm` holds the object.
  bool Grasped(Arm arm) const;
  // Whether the object is where the task wants it, released and at rest.
  bool TaskSuccess() const;

  int step() const { return step_; }
  double control_dt() const { return 1.0 / options_.control_hz; }
  const SceneSpec& scene() const { return scene_; }

  // MuJoCo internals for the library's renderer and IK (src/sim_impl.h).
  struct Impl;
  Impl* impl() const { return impl_.get(); }

 private:
  Sim(const SceneSpec& scene, const SimOptions& options);
  void UpdateGrasp(int arm);

  SceneSpec scene_;
  SimOptions options_;
  std::unique_ptr<Impl> impl_;
  int step_ = 0;
};

}  // namespace wla3::g1sim
