// The scripted expert: plans a whole demonstration from the initial scene with Ceres
// inverse kinematics for the acting arm, along collision-checked waypoints, with noise
// for diversity, and labels every step with its motion primitive.
//
//   auto sim = Sim::Create(MakeScene(task, setting, family, seed), {});
//   auto expert = Expert::Plan(**sim, {.seed = seed});
//   for (int t = 0; t < expert->size(); ++t) (*sim)->Step(expert->At(t).action);
//
// Waypoints: pre-grasp above the object, grasp, lift to a transit height that clears
// every obstacle between object and target (shelf, bookshelf dividers, bin rim),
// transport, place (or drop into the bin), release, retreat home. Every planned step
// is checked for robot–scene and carried-object–scene contacts on scratch kinematics;
// a colliding plan is re-planned with more clearance.
#pragma once

#include <cstdint>
#include <memory>
#include <string_view>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/g1sim/sim.h"

namespace wla3::g1sim {

enum class Primitive : uint8_t {
  kReach = 0,
  kGrasp = 1,
  kLift = 2,
  kTransport = 3,
  kPlace = 4,
  kRelease = 5,
  kRetreat = 6,
};
constexpr int kNumPrimitives = 7;
std::string_view PrimitiveName(Primitive p);
// "reach", "grasp", ..., indexed by the enum value.
const std::vector<std::string>& PrimitiveNames();

struct ExpertOptions {
  uint64_t seed = 0;   // noise stream; Default: 0
  double noise = 1.0;  // scale of all noise (0 = the nominal plan); Default: 1
  bool check_collisions = true;
  int max_replans = 5;  // extra clearance attempts after a colliding plan
  Status Validate() const;
};

struct ExpertStep {
  NativeVector action{};
  Primitive label = Primitive::kReach;
};

struct ExpertStats {
  int replans = 0;          // plans rejected by the collision check
  double max_pos_err = 0;   // worst IK position error over the plan, m
  double max_rot_err = 0;   // rad
  int collisions_left = 0;  // contacts in the final plan (0 unless out of replans)
};

class Expert {
 public:
  // Plans from the current state of `sim`: normally right after Reset(); from any later
  // state a takeover (the arm goes from where it is; a pick of the object from where it
  // lies, or, while the acting hand holds it, the rest of the task: lift, transport,
  // place with the object as it sits in the hand, release, retreat). Errors:
  // FailedPrecondition when a waypoint is out of the acting arm's reach.
  static Expected<std::unique_ptr<Expert>> Plan(const Sim& sim, const ExpertOptions& options);

  int size() const { return static_cast<int>(plan_.size()); }
  // Step t of the plan; past the end, the last step (hold still).
  const ExpertStep& At(int t) const;
  const std::vector<ExpertStep>& plan() const { return plan_; }
  const ExpertStats& stats() const { return stats_; }
  Arm arm() const { return arm_; }

 private:
  Expert() = default;
  std::vector<ExpertStep> plan_;
  ExpertStats stats_;
  Arm arm_ = Arm::kLeft;
};

}  // namespace wla3::g1sim
