// Inverse kinematics of one G1 arm, solved with Ceres on MuJoCo's forward kinematics
// (private to the g1sim library; ik.cc is the only file that includes Ceres).
#pragma once

#include <mujoco/mujoco.h>

#include <array>

#include "sim_impl.h"

namespace wla3::g1sim {

using ArmJoints = std::array<double, 7>;

struct IkResult {
  ArmJoints q{};
  double pos_err = 0;  // m
  double rot_err = 0;  // rad
  bool ok = false;     // within the tolerances below
};

struct IkOptions {
  double rot_weight = 0.25;  // metres of position error worth one radian of rotation
  double reg_weight = 0.01;  // pull towards the seed, per radian (keeps paths smooth)
  int max_iterations = 60;
  double pos_tol = 0.004;  // m
  double rot_tol = 0.05;   // rad
};

// Solves for the arm joints that put the tool centre point of `arm` at `pos` with the
// orientation `rot` (row-major 3×3, world frame), starting from `seed`, inside the
// joint limits. Owns scratch MuJoCo data; the Sim must outlive it.
class ArmIk {
 public:
  explicit ArmIk(const Sim::Impl& sim);
  ~ArmIk();
  ArmIk(const ArmIk&) = delete;
  ArmIk& operator=(const ArmIk&) = delete;

  IkResult Solve(int arm, const double pos[3], const double rot[9], const ArmJoints& seed,
                 const IkOptions& options = {});
  // Forward kinematics: tool centre point position and orientation for joints `q`.
  void Forward(int arm, const ArmJoints& q, double pos[3], double rot[9]);

 private:
  const Sim::Impl& sim_;
  mjData* d_;
};

}  // namespace wla3::g1sim
