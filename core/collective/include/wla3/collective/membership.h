// Elastic membership in the style of Horovod Elastic: heartbeats with a finite lease,
// and agreement on numbered generations of members.
//
// Every member publishes its Presence every heartbeat_ms from a background thread. A
// member not heard from for lease_ms (or announcing kLeaving) is lost. A generation is
// formed when every member of a proposed view proposes the same view for the same
// generation number; the ranks are the sorted member ids. Any member already active in
// the new generation settles the question for latecomers. The member with the highest
// committed step (ties: the lowest id) is the root that broadcasts state afterwards.
//
//   Membership membership(transport, {.min_world = 2, .initial_world = 3});
//   WLA3_ASSIGN_OR_RETURN(Generation g, membership.Form(0, Deadline::InMillis(20000)));
//   comm.SetGeneration(g.id, g.members, ...); membership.SetActive(g);
//   ... a collective fails with Unavailable (CheckView saw a lost member) ...
//   WLA3_ASSIGN_OR_RETURN(g, membership.Form(g.id, deadline));   // survivors re-form
//
// Below min_world members, Form fails after its bounded wait with FailedPrecondition
// naming who is left. Thread-safety: all methods are thread-safe. The Transport must
// outlive the Membership.
#pragma once

#include <atomic>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "wla3/collective/transport.h"
#include "wla3/common/status.h"

namespace wla3::collective {

struct MembershipOptions {
  // Fewest members a generation may have. Default: 1. REQUIRES: 1 <= min_world.
  int min_world = 1;
  // Most members a generation may have; extra joiners wait. Default: kMaxMembers.
  // REQUIRES: min_world <= max_world <= kMaxMembers.
  int max_world = kMaxMembers;
  // Members the first generation waits for (the job's initial world size).
  // Default: 1. REQUIRES: min_world <= initial_world <= max_world.
  int initial_world = 1;
  // A member silent for longer is lost. Unit: ms. Default: 1500. REQUIRES: >
  // 2 * heartbeat_ms.
  int64_t lease_ms = 1500;
  // Heartbeat period. Unit: ms. Default: 100. REQUIRES: > 0.
  int64_t heartbeat_ms = 100;

  Status Validate() const;
};

struct Generation {
  uint32_t id = 0;
  std::vector<uint16_t> members;  // sorted: rank r is members[r]
  uint64_t view = 0;              // bitmask of members
  uint16_t root = 0;              // member whose state every member adopts
  uint64_t root_step = 0;         // its committed step
};

// A generation of `view` as member `self` (whose own committed step is `self_step`)
// forms it from the presences it sees (ReadPresences: every member but itself): its
// members in order, and its root, the member with the highest committed step, the
// lowest id on a tie. Every member of the view must pick the same root, whether it
// agreed on the proposal itself or found the generation already started by another,
// so both ways of Membership::Form use this one rule.
Generation MakeGeneration(uint32_t id, uint64_t view, const std::vector<Presence>& seen,
                          uint16_t self, uint64_t self_step);

class Membership {
 public:
  Membership(Transport* transport, MembershipOptions options);
  // Announces kLeaving, then stops the heartbeat thread.
  ~Membership();
  Membership(const Membership&) = delete;
  Membership& operator=(const Membership&) = delete;

  // Agrees on the generation after `last_generation` (0: this member has none yet and
  // joins whatever generation the others form next). Waits up to `deadline`.
  // Errors: FailedPrecondition when fewer than min_world (initial_world for the first
  // generation) members remain by the deadline, naming them.
  Expected<Generation> Form(uint32_t last_generation, Deadline deadline);

  // This member trains in `g` (heartbeats say so).
  void SetActive(const Generation& g);
  // Its last in-memory commit (reported while proposing; picks the root).
  void SetCommittedStep(uint64_t step);
  // Announces that this member is finished; peers drop it without waiting for the lease.
  void SetLeaving();

  // OK while every member of `view` but this one is alive; otherwise Unavailable naming
  // the lost members and how long they have been silent.
  Status CheckView(uint64_t view);
  // Alive members that ask to join (state kJoining), as a bitmask.
  uint64_t Joining();
  const MembershipOptions& options() const { return options_; }

 private:
  void HeartbeatLoop();
  void Publish();

  Transport* transport_;
  MembershipOptions options_;
  std::mutex mu_;
  Presence me_;
  std::vector<Presence> peers_;  // scratch, guarded by mu_
  std::atomic<bool> stop_{false};
  std::thread heartbeat_;
};

// "[0,2,5]" for a member bitmask.
std::string FormatMembers(uint64_t view);

}  // namespace wla3::collective
