// How every simulated G1 episode starts and when it counts as a success. The recorder,
// the DDS robot loop, expert-serve and replay all follow these rules, so that a
// recorded episode, a closed-loop run of the same seed and a replay of the recording
// begin from the same state and are judged the same way.
#pragma once

#include "wla3/g1sim/sim.h"

namespace wla3::g1sim {

// Control steps of the home action before step 0, so that the object and the lift rest
// on their contacts before anyone (the expert's planner, a policy) looks at the scene.
inline constexpr int kSettleSteps = 5;

inline void Settle(Sim& sim) {
  for (int i = 0; i < kSettleSteps; ++i) sim.Step(sim.HomeAction());
}

// Success is the goal holding for `hold` consecutive control steps: one step with the
// object momentarily in place (bouncing through the target) must not count.
class SuccessHold {
 public:
  explicit SuccessHold(int hold) : hold_(hold) {}
  // Call once per control step, after the step, with whether the goal is met. True from
  // the step on which the goal has held `hold` steps in a row (callers stop there).
  bool Observe(bool goal_met) {
    held_ = goal_met ? held_ + 1 : 0;
    return held_ >= hold_;
  }

 private:
  int hold_;
  int held_ = 0;
};

}  // namespace wla3::g1sim
