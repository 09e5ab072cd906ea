// MuJoCo handles and indices behind Sim (private to the g1sim library).
#pragma once

#include <mujoco/mujoco.h>

#include <array>

#include "wla3/g1sim/sim.h"

namespace wla3::g1sim {

struct Sim::Impl {
  mjModel* m = nullptr;
  mjData* d = nullptr;
  int substeps = 20;
  // Per native coordinate 0..13: the arm joint's qpos/dof address and actuator.
  std::array<int, 14> joint_qpos{}, joint_act{};
  // Per arm: finger joints (a, b) qpos addresses and actuators, pad geoms.
  std::array<std::array<int, 2>, 2> finger_qpos{}, finger_act{}, pad_geom{};
  std::array<int, 2> hand_body{}, tcp_site{}, weld{};
  std::array<bool, 2> welded{};
  int object_body = -1, object_geom = -1, object_qpos = -1, object_dof = -1;
  int lift_qpos = -1, head_yaw_qpos = -1, head_pitch_qpos = -1;
  int lift_act = -1, head_yaw_act = -1, head_pitch_act = -1;
  NativeVector low{}, high{}, home{};
  std::array<double, 7> object_qpos0{};

  ~Impl() {
    if (d) mj_deleteData(d);
    if (m) mj_deleteModel(m);
  }
};

// Sets the 14 arm joints of `d` from a native vector (grippers ignored) and runs
// forward kinematics; used by the IK and the planner on scratch data.
void SetArmJoints(const Sim::Impl& s, mjData* d, const NativeVector& q);

}  // namespace wla3::g1sim
