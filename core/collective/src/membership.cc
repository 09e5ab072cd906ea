#include "wla3/collective/membership.h"

#include <algorithm>
#include <bit>
#include <sstream>

#include "wla3/common/check.h"
#include "wla3/common/log.h"

namespace wla3::collective {

std::string FormatMembers(uint64_t view) {
  std::ostringstream out;
  out << "[";
  bool first = true;
  for (int m = 0; m < kMaxMembers; ++m) {
    if ((view >> m) & 1) {
      out << (first ? "" : ",") << m;
      first = false;
    }
  }
  out << "]";
  return out.str();
}

Status MembershipOptions::Validate() const {
  if (min_world < 1) return Status::InvalidArgument("MembershipOptions::min_world must be >= 1");
  if (max_world < min_world || max_world > kMaxMembers) {
    return Status::InvalidArgument("MembershipOptions::max_world must be in [min_world, " +
                                   std::to_string(kMaxMembers) + "]");
  }
  if (initial_world < min_world || initial_world > max_world) {
    return Status::InvalidArgument(
        "MembershipOptions::initial_world must be in [min_world, max_world], got " +
        std::to_string(initial_world));
  }
  if (heartbeat_ms <= 0)
    return Status::InvalidArgument("MembershipOptions::heartbeat_ms must be > 0");
  if (lease_ms <= 2 * heartbeat_ms) {
    return Status::InvalidArgument("MembershipOptions::lease_ms must be > 2 * heartbeat_ms");
  }
  return Status::Ok();
}

Membership::Membership(Transport* transport, MembershipOptions options)
    : transport_(transport), options_(options) {
  WLA3_CHECK(transport_ != nullptr);
  Status s = options_.Validate();
  WLA3_CHECK(s.ok()) << s.ToString();
  me_.member = transport_->member();
  me_.state = PresenceState::kJoining;
  peers_.reserve(kMaxMembers);
  Publish();
  heartbeat_ = std::thread([this] { HeartbeatLoop(); });
}

Membership::~Membership() {
  SetLeaving();
  stop_ = true;
  heartbeat_.join();
}

void Membership::Publish() {
  std::lock_guard<std::mutex> lock(mu_);
  me_.seq++;
  (void)transport_->PublishPresence(me_);
}

void Membership::HeartbeatLoop() {
  while (!stop_) {
    // Sleep in short slices so that destruction is prompt.
    const Deadline next = Deadline::InMillis(options_.heartbeat_ms);
    while (!stop_ && !next.Expired()) {
      std::this_thread::sleep_for(
          std::min<std::chrono::nanoseconds>(next.Remaining(), std::chrono::milliseconds(20)));
    }
    if (!stop_) Publish();
  }
}

void Membership::SetActive(const Generation& g) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    me_.state = PresenceState::kActive;
    me_.generation = g.id;
    me_.view = g.view;
  }
  Publish();
}

void Membership::SetCommittedStep(uint64_t step) {
  std::lock_guard<std::mutex> lock(mu_);
  me_.committed_step = step;
}

void Membership::SetLeaving() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    me_.state = PresenceState::kLeaving;
  }
  Publish();
}

namespace {

bool Alive(const Presence& p, int64_t lease_ms) {
  return p.age_ms <= lease_ms && p.state != PresenceState::kLeaving;
}

}  // namespace

Status Membership::CheckView(uint64_t view) {
  std::lock_guard<std::mutex> lock(mu_);
  transport_->ReadPresences(&peers_);
  uint64_t seen = 0;
  uint64_t lost = 0;
  std::ostringstream detail;
  for (const Presence& p : peers_) {
    if (!((view >> p.member) & 1) || p.member == me_.member) continue;
    seen |= uint64_t{1} << p.member;
    if (!Alive(p, options_.lease_ms)) {
      lost |= uint64_t{1} << p.member;
      detail << " member " << p.member
             << (p.state == PresenceState::kLeaving
                     ? " left"
                     : " silent for " + std::to_string(p.age_ms) + " ms");
    }
  }
  lost |= view & ~seen & ~(uint64_t{1} << me_.member);
  if (lost == 0) return Status::Ok();
  return Status::Unavailable("members " + FormatMembers(lost) + " lost (lease " +
                             std::to_string(options_.lease_ms) + " ms):" + detail.str());
}

uint64_t Membership::Joining() {
  std::lock_guard<std::mutex> lock(mu_);
  transport_->ReadPresences(&peers_);
  uint64_t joining = 0;
  for (const Presence& p : peers_) {
    if (p.member != me_.member && Alive(p, options_.lease_ms) &&
        p.state == PresenceState::kJoining) {
      joining |= uint64_t{1} << p.member;
    }
  }
  return joining;
}

Generation MakeGeneration(uint32_t id, uint64_t view, const std::vector<Presence>& seen,
                          uint16_t self, uint64_t self_step) {
  Generation g;
  g.id = id;
  g.view = view;
  bool have_root = false;
  for (int m = 0; m < kMaxMembers; ++m) {
    if (!((view >> m) & 1)) continue;
    g.members.push_back(static_cast<uint16_t>(m));
    uint64_t step = 0;
    if (m == self) {
      step = self_step;
    } else {
      for (const Presence& p : seen)
        if (p.member == m) step = p.committed_step;
    }
    if (!have_root || step > g.root_step) {
      g.root_step = step;
      g.root = static_cast<uint16_t>(m);
      have_root = true;
    }
  }
  return g;
}

namespace {

// `view` less members until at most `max_world` remain: those with state first (the
// highest committed step), then the lowest ids; `self` always stays.
uint64_t KeepAtMost(uint64_t view, int max_world, const std::vector<Presence>& seen,
                    uint16_t self) {
  while (std::popcount(view) > max_world) {
    int drop = -1;
    uint64_t drop_step = UINT64_MAX;
    for (const Presence& p : seen) {
      if (!((view >> p.member) & 1) || p.member == self) continue;
      if (p.committed_step < drop_step || (p.committed_step == drop_step && p.member > drop)) {
        drop = p.member;
        drop_step = p.committed_step;
      }
    }
    if (drop < 0) break;
    view &= ~(uint64_t{1} << drop);
  }
  return view;
}

}  // namespace

Expected<Generation> Membership::Form(uint32_t last_generation, Deadline deadline) {
  const uint16_t self = transport_->member();
  const uint64_t self_bit = uint64_t{1} << self;
  const int need = last_generation == 0 ? options_.initial_world : options_.min_world;
  const int64_t t0 = MonotonicNanos();
  uint64_t view = 0;
  uint32_t target = last_generation + 1;
  bool proposing = false;
  std::vector<Presence> seen;
  seen.reserve(kMaxMembers);
  // This member's committed step, which the heartbeat thread publishes.
  auto own_step = [&] {
    std::lock_guard<std::mutex> lock(mu_);
    return me_.committed_step;
  };
  while (true) {
    transport_->ReadPresences(&seen);
    // A generation someone already started, with this member in it, is final.
    for (const Presence& p : seen) {
      if (Alive(p, options_.lease_ms) && p.state == PresenceState::kActive &&
          p.generation > last_generation && (p.view & self_bit) && p.member != self) {
        return MakeGeneration(p.generation, p.view, seen, self, own_step());
      }
    }
    // Whom this member can see, and which generation number the others are heading to.
    uint64_t alive = self_bit;
    uint32_t highest_active = 0;
    uint32_t proposed_with_me = 0;
    for (const Presence& p : seen) {
      if (p.member == self || !Alive(p, options_.lease_ms)) continue;
      if (p.state == PresenceState::kActive && p.generation > last_generation) {
        highest_active = std::max(highest_active, p.generation);
      }
      if (p.state == PresenceState::kProposing && (p.view & self_bit)) {
        proposed_with_me = std::max(proposed_with_me, p.generation);
      }
      // A member active in a generation this one has never seen only counts once it
      // proposes; until then it is busy training without us.
      if (p.state == PresenceState::kActive && p.generation > last_generation &&
          !(p.view & self_bit)) {
        continue;
      }
      alive |= uint64_t{1} << p.member;
    }
    if (proposed_with_me > target) target = proposed_with_me;
    // Others already train in a generation newer than this member's without it: a new
    // process, or a member that was fenced (stopped or cut off past the lease). It asks
    // to join, as a new member would, and takes the running state when it is invited;
    // proposing instead would wait for members that are busy without it.
    const bool wait_for_invitation = highest_active > 0 && proposed_with_me == 0;
    view = KeepAtMost(alive, options_.max_world, seen, self);
    if (wait_for_invitation) {
      // It may have proposed before it discovered the running generation: go back to
      // asking to join, which is what the running members look for.
      bool changed = false;
      {
        std::lock_guard<std::mutex> lock(mu_);
        changed = me_.state != PresenceState::kJoining;
        me_.state = PresenceState::kJoining;
        me_.generation = 0;
        me_.view = 0;
      }
      if (changed) Publish();
      proposing = false;
    } else {
      bool changed = false;
      {
        std::lock_guard<std::mutex> lock(mu_);
        changed =
            me_.state != PresenceState::kProposing || me_.generation != target || me_.view != view;
        me_.state = PresenceState::kProposing;
        me_.generation = target;
        me_.view = view;
      }
      if (changed) Publish();
      proposing = true;
    }
    if (proposing && std::popcount(view) >= need) {
      bool agreed = true;
      for (int m = 0; m < kMaxMembers && agreed; ++m) {
        if (!((view >> m) & 1) || m == self) continue;
        auto it = std::find_if(seen.begin(), seen.end(),
                               [&](const Presence& p) { return p.member == m; });
        agreed = it != seen.end() && Alive(*it, options_.lease_ms) &&
                 (it->state == PresenceState::kProposing || it->state == PresenceState::kActive) &&
                 it->generation == target && it->view == view;
      }
      if (agreed) {
        return MakeGeneration(target, view, seen, self, own_step());
      }
    }
    if (deadline.Expired()) {
      std::ostringstream out;
      out << "generation " << target << " not formed after " << (MonotonicNanos() - t0) / 1000000
          << " ms: members alive " << FormatMembers(alive) << " (" << std::popcount(alive)
          << "), need at least " << need
          << (last_generation == 0 ? " (initial world size)" : " (min world size)");
      if (wait_for_invitation) out << "; not invited by the running generation";
      return Status::FailedPrecondition(out.str());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(
        std::max<int64_t>(1, std::min<int64_t>(10, options_.heartbeat_ms / 4))));
  }
}

}  // namespace wla3::collective
