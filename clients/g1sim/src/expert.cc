#include "wla3/g1sim/expert.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "ik.h"
#include "sim_impl.h"
#include "wla3/common/hash.h"

namespace wla3::g1sim {
namespace {

constexpr double kPi = 3.14159265358979323846;

class Rng {
 public:
  explicit Rng(uint64_t seed) : s_(seed) {}
  double Uniform(double lo, double hi) {
    uint64_t z = (s_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    z ^= z >> 31;
    return lo + (hi - lo) * static_cast<double>(z >> 11) * 0x1.0p-53;
  }

 private:
  uint64_t s_;
};

double YawOf(const Quat& q) {
  return std::atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]));
}
double Wrap(double a) {
  while (a > kPi) a -= 2 * kPi;
  while (a < -kPi) a += 2 * kPi;
  return a;
}
// The angle among a + k*pi closest to `ref` (a parallel gripper is symmetric under pi).
double ClosestHalfTurn(double a, double ref) {
  double best = a, best_d = 1e9;
  for (int k = -3; k <= 3; ++k) {
    const double c = a + k * kPi;
    if (std::fabs(c - ref) < best_d) best = c, best_d = std::fabs(c - ref);
  }
  return best;
}
void RotZ(double yaw, double R[9]) {
  const double c = std::cos(yaw), s = std::sin(yaw);
  const double v[9] = {c, -s, 0, s, c, 0, 0, 0, 1};
  std::copy(v, v + 9, R);
}
double MinJerk(double t) { return t * t * t * (10 - 15 * t + 6 * t * t); }

struct Waypoint {
  Vec3 p;
  double yaw;
};

// One straight-line (Cartesian) or joint-space segment of the plan.
struct Segment {
  Waypoint to;
  int steps;
  double grip_from, grip_to;  // gripper width command ramps over the first ramp_steps
  int ramp_steps;
  Primitive label;
  bool carried;
  bool joint_space_home = false;
};

struct Clearance {
  double transit = 0, pregrasp = 0, retreat = 0;
};

class Planner {
 public:
  Planner(const Sim& sim, const ExpertOptions& options)
      : sim_(sim),
        s_(*sim.impl()),
        ik_(s_),
        options_(options),
        arm_(static_cast<int>(sim.scene().arm)) {
    check_ = mj_makeData(s_.m);
  }
  ~Planner() { mj_deleteData(check_); }

  Status Run(std::vector<ExpertStep>* plan, ExpertStats* stats) {
    Clearance c;
    for (int attempt = 0;; ++attempt) {
      // The same noise draws on every attempt: only the clearances change.
      rng_ = Rng(Hash64("expert/" + std::to_string(options_.seed) + "/" +
                        std::to_string(sim_.scene().seed)));
      plan->clear();
      stats->max_pos_err = stats->max_rot_err = 0;
      WLA3_RETURN_IF_ERROR(Build(c, plan, stats));
      if (!options_.check_collisions) return Status::Ok();
      const int where = FirstCollision(*plan, &stats->collisions_left);
      if (where < 0) {
        stats->collisions_left = 0;
        return Status::Ok();
      }
      if (attempt >= options_.max_replans) return Status::Ok();  // best effort, reported
      ++stats->replans;
      const Primitive p = labels_[where];
      if (p == Primitive::kReach || p == Primitive::kGrasp)
        c.pregrasp += 0.03;
      else if (p == Primitive::kRetreat || p == Primitive::kRelease)
        c.retreat += 0.03;
      else
        c.transit += 0.03;
    }
  }

 private:
  double N(double scale) { return options_.noise * rng_.Uniform(-scale, scale); }
  double Stretch() { return 1 + options_.noise * rng_.Uniform(-0.12, 0.18); }

  Status Build(const Clearance& c, std::vector<ExpertStep>* plan, ExpertStats* stats) {
    const SceneSpec& sc = sim_.scene();
    const double top = Geometry::kTableTop;
    const Vec3 obj = sim_.ObjectPos();
    const double obj_yaw = YawOf(sim_.ObjectQuat());
    const Vec3& half = sc.object_half;
    const double obj_bottom_below_center = sc.object_sphere ? half[0] : half[2];

    // Grasp height of the tool centre point relative to the object centre.
    double dz;
    if (sc.task == Task::kBook)
      dz = half[2] - 0.025;
    else if (sc.object_sphere)
      dz = 0.0;
    else
      dz = std::max(0.0, top + 0.016 - obj[2]);

    // Taking over a hand that holds the object: the rest of the task from here, with the
    // object where it sits in the hand (the grasp is not redone).
    held_ = sim_.Grasped(static_cast<Arm>(arm_));
    Vec3 p0;
    Quat q0;
    sim_.EndPose(static_cast<Arm>(arm_), &p0, &q0);
    if (held_) dz = p0[2] - obj[2];

    const double hand_yaw = held_              ? YawOf(q0)
                            : sc.object_sphere ? 0.0
                                               : ClosestHalfTurn(Wrap(obj_yaw), 0.0);
    Waypoint grasp{{obj[0] + N(0.003), obj[1] + N(0.003), obj[2] + dz}, hand_yaw};
    Waypoint pregrasp{{grasp.p[0], grasp.p[1],
                       grasp.p[2] + 0.10 + c.pregrasp + options_.noise * rng_.Uniform(0, 0.03)},
                      hand_yaw + N(0.05)};

    Vec3 place = sc.target_pos;
    const double xy_noise = sc.task == Task::kBook ? 0.003 : 0.005;
    place[0] += N(xy_noise);
    place[1] += N(xy_noise);
    place[2] += dz + (sc.task == Task::kTrash ? 0.0 : 0.006);
    // The hand turns so that the object lands at the target's yaw; a held object may sit
    // off-centre and turned in the hand, which the placing pose carries along.
    double place_yaw = sc.object_sphere ? hand_yaw : ClosestHalfTurn(sc.target_yaw, hand_yaw);
    if (held_) {
      place[0] += p0[0] - obj[0];
      place[1] += p0[1] - obj[1];
      if (!sc.object_sphere)
        place_yaw = ClosestHalfTurn(sc.target_yaw + Wrap(hand_yaw - obj_yaw), hand_yaw);
    }

    // Transit: the carried object's bottom clears every obstacle box the straight path
    // from object to target passes over.
    const double reach_xy = std::sqrt(half[0] * half[0] + half[1] * half[1]) + 0.008;
    double bottom_min = top + 0.05;
    for (int g = 0; g < s_.m->ngeom; ++g) {
      if (s_.m->geom_type[g] != mjGEOM_BOX || s_.m->geom_contype[g] != 1 || g == s_.object_geom ||
          s_.m->geom_bodyid[g] != 0)
        continue;
      const mjtNum* gp = s_.m->geom_pos + 3 * g;
      const mjtNum* gs = s_.m->geom_size + 3 * g;
      if (gp[2] + gs[2] < top + 0.001 || gs[2] > 0.5) continue;  // table, floor, wall
      if (SegmentHitsBox(obj, place, gp, gs, reach_xy))
        bottom_min = std::max(bottom_min, gp[2] + gs[2] + 0.035);
    }
    const double transit_z = bottom_min + obj_bottom_below_center + dz + c.transit +
                             options_.noise * rng_.Uniform(0, 0.02);
    Waypoint lift{{grasp.p[0], grasp.p[1], std::max(transit_z, pregrasp.p[2] - 0.03)}, hand_yaw};
    if (held_) lift = {{p0[0], p0[1], std::max(transit_z, p0[2])}, hand_yaw};
    Waypoint preplace{{place[0], place[1], lift.p[2]}, place_yaw};
    if (sc.task == Task::kTrash) place[2] = std::min(place[2], preplace.p[2]);
    Waypoint placed{place, place_yaw};
    Waypoint up{{place[0], place[1], place[2] + 0.07 + c.retreat}, place_yaw};
    Waypoint retreat{{place[0] - 0.10, place[1], place[2] + 0.11 + c.retreat}, place_yaw};

    const double open = kGripperOpen;
    std::vector<Segment> segs = {
        {pregrasp, Steps(40), open, open, 1, Primitive::kReach, false},
        {grasp, Steps(24), open, open, 1, Primitive::kReach, false},
        {grasp, Steps(14), open, 0.0, 9, Primitive::kGrasp, false},
        {lift, Steps(24), 0.0, 0.0, 1, Primitive::kLift, true},
        {preplace, Steps(44), 0.0, 0.0, 1, Primitive::kTransport, true},
        {placed, Steps(24), 0.0, 0.0, 1, Primitive::kPlace, true},
        {placed, 10, 0.0, open, 4, Primitive::kRelease, false},
        {up, Steps(14), open, open, 1, Primitive::kRetreat, false},
        {retreat, Steps(12), open, open, 1, Primitive::kRetreat, false},
        {retreat, Steps(30), open, open, 1, Primitive::kRetreat, false, true},
        {retreat, 12, open, open, 1, Primitive::kRetreat, false, true},
    };
    if (held_) segs.erase(segs.begin(), segs.begin() + 3);  // reach and grasp are done

    labels_.clear();
    NativeVector action = s_.home;
    ArmJoints q{};
    for (int j = 0; j < 7; ++j) q[j] = sim_.State()[arm_ * 7 + j];
    Waypoint from{p0, YawOf(q0)};
    ArmJoints home{};
    for (int j = 0; j < 7; ++j) home[j] = s_.home[arm_ * 7 + j];
    for (const Segment& seg : segs) {
      const ArmJoints q_start = q;
      for (int k = 1; k <= seg.steps; ++k) {
        const double t = MinJerk(static_cast<double>(k) / seg.steps);
        if (seg.joint_space_home) {
          for (int j = 0; j < 7; ++j) q[j] = q_start[j] + t * (home[j] - q_start[j]);
        } else {
          double pos[3], R[9];
          for (int i = 0; i < 3; ++i) pos[i] = from.p[i] + t * (seg.to.p[i] - from.p[i]);
          RotZ(from.yaw + t * (seg.to.yaw - from.yaw), R);
          const IkResult r = SolveRobust(pos, R, q, home);
          q = r.q;
          stats->max_pos_err = std::max(stats->max_pos_err, r.pos_err);
          stats->max_rot_err = std::max(stats->max_rot_err, r.rot_err);
        }
        const double g = k >= seg.ramp_steps
                             ? seg.grip_to
                             : seg.grip_from + (seg.grip_to - seg.grip_from) * k / seg.ramp_steps;
        for (int j = 0; j < 7; ++j) action[arm_ * 7 + j] = q[j];
        action[14 + arm_] = g;
        plan->push_back({action, seg.label});
        labels_.push_back(seg.label);
        carried_.resize(labels_.size());
        carried_.back() = seg.carried;
      }
      if (!seg.joint_space_home) from = seg.to;
    }
    if (stats->max_pos_err > 0.02)
      return Status::FailedPrecondition("expert: the target is out of reach of the " +
                                        std::string(ArmName(sc.arm)) + " arm (IK error " +
                                        std::to_string(stats->max_pos_err) + " m)");
    // Remember the planned grasp configuration for carrying the object in the check.
    grasp_step_ = 0;
    for (size_t i = 0; i < labels_.size(); ++i)
      if (labels_[i] == Primitive::kGrasp) grasp_step_ = static_cast<int>(i);
    return Status::Ok();
  }

  // Warm-started IK; when it stalls (a joint limit or a local minimum), restarts from
  // the home posture and from perturbed seeds and keeps the best answer.
  IkResult SolveRobust(const double pos[3], const double R[9], const ArmJoints& seed,
                       const ArmJoints& home) {
    IkResult best = ik_.Solve(arm_, pos, R, seed);
    if (best.ok) return best;
    auto score = [](const IkResult& r) { return r.pos_err + 0.1 * r.rot_err; };
    Rng restart(Hash64(pos, sizeof(double) * 3));
    for (int k = 0; k < 6 && !best.ok; ++k) {
      ArmJoints s0 = k == 0 ? home : seed;
      if (k > 0)
        for (int j = 0; j < 7; ++j) s0[j] += restart.Uniform(-0.6, 0.6);
      IkOptions o;
      o.reg_weight = 0.001;
      IkResult r = ik_.Solve(arm_, pos, R, s0, o);
      if (r.ok || score(r) < score(best)) {
        // Polish with the normal pull towards the warm start so the path stays smooth.
        IkResult p = ik_.Solve(arm_, pos, R, r.q);
        best = p.ok || score(p) < score(r) ? p : r;
      }
    }
    return best;
  }

  int Steps(int nominal) { return std::max(6, static_cast<int>(std::lround(nominal * Stretch()))); }

  static bool SegmentHitsBox(const Vec3& a, const Vec3& b, const mjtNum* c, const mjtNum* h,
                             double inflate) {
    for (int k = 0; k <= 20; ++k) {
      const double t = k / 20.0;
      const double x = a[0] + t * (b[0] - a[0]), y = a[1] + t * (b[1] - a[1]);
      if (std::fabs(x - c[0]) < h[0] + inflate && std::fabs(y - c[1]) < h[1] + inflate) return true;
    }
    return false;
  }

  // Index of the first planned step whose kinematic pose has the robot (or the
  // carried object, while transported) in contact with the scene; -1 if none.
  int FirstCollision(const std::vector<ExpertStep>& plan, int* count) {
    const mjModel* m = s_.m;
    mju_copy(check_->qpos, s_.d->qpos, m->nq);
    // The object's pose in the hand frame at the grasp (now, when it is held already), for
    // carrying it along.
    SetArmJoints(s_, check_, held_ ? sim_.State() : plan[grasp_step_].action);
    const int h = s_.hand_body[arm_], o = s_.object_body;
    mjtNum hinv[4], rel_p[3], rel_q[4], diff[3];
    mju_negQuat(hinv, check_->xquat + 4 * h);
    mju_sub3(diff, check_->xpos + 3 * o, check_->xpos + 3 * h);
    mju_rotVecQuat(rel_p, diff, hinv);
    mju_mulQuat(rel_q, hinv, check_->xquat + 4 * o);
    int first = -1;
    *count = 0;
    // After the release the object rests where it was put down: the arm must not
    // sweep it away on the way home.
    int last_carried = -1;
    for (size_t i = 0; i < plan.size(); ++i)
      if (carried_[i]) last_carried = static_cast<int>(i);
    for (size_t i = 0; i < plan.size(); i += 2) {
      mju_copy(check_->qpos, s_.d->qpos, m->nq);
      const bool parked = last_carried >= 0 && static_cast<int>(i) > last_carried;
      SetArmJoints(s_, check_, plan[parked ? last_carried : i].action);
      const bool moving_object = carried_[i] || parked;
      if (moving_object) {
        mjtNum p[3], q[4];
        mju_rotVecQuat(p, rel_p, check_->xquat + 4 * h);
        mju_addTo3(p, check_->xpos + 3 * h);
        mju_mulQuat(q, check_->xquat + 4 * h, rel_q);
        mju_copy3(check_->qpos + s_.object_qpos, p);
        mju_copy4(check_->qpos + s_.object_qpos + 3, q);
        mj_kinematics(m, check_);
      }
      if (parked) SetArmJoints(s_, check_, plan[i].action);
      mj_collision(m, check_);
      bool hit = false;
      for (int c = 0; c < check_->ncon && !hit; ++c) {
        const int g1 = check_->contact[c].geom1, g2 = check_->contact[c].geom2;
        const bool r1 = m->geom_contype[g1] == 2, r2 = m->geom_contype[g2] == 2;
        const bool o1 = g1 == s_.object_geom, o2 = g2 == s_.object_geom;
        if ((r1 && !o2 && !r2) || (r2 && !o1 && !r1)) hit = true;  // robot vs scene
        if (labels_[i] == Primitive::kRetreat && ((r1 && o2) || (r2 && o1)))
          hit = true;  // robot vs the object it has put down
        if (labels_[i] == Primitive::kTransport && (o1 || o2) && !(r1 || r2) &&
            check_->contact[c].dist < -0.001)
          hit = true;  // carried object vs scene
      }
      if (hit) {
        ++*count;
        if (first < 0) first = static_cast<int>(i);
      }
    }
    return first;
  }

  const Sim& sim_;
  const Sim::Impl& s_;
  ArmIk ik_;
  ExpertOptions options_;
  int arm_;
  Rng rng_{0};
  mjData* check_;
  std::vector<Primitive> labels_;
  std::vector<bool> carried_;
  int grasp_step_ = 0;
  bool held_ = false;  // the acting hand held the object when planning started
};

}  // namespace

std::string_view PrimitiveName(Primitive p) { return PrimitiveNames()[static_cast<int>(p)]; }

const std::vector<std::string>& PrimitiveNames() {
  static const std::vector<std::string> v = {"reach", "grasp",   "lift",   "transport",
                                             "place", "release", "retreat"};
  return v;
}

Status ExpertOptions::Validate() const {
  if (!(noise >= 0 && noise <= 3))
    return Status::InvalidArgument("ExpertOptions: noise must be within 0..3");
  if (max_replans < 0 || max_replans > 20)
    return Status::InvalidArgument("ExpertOptions: max_replans must be within 0..20");
  return Status::Ok();
}

Expected<std::unique_ptr<Expert>> Expert::Plan(const Sim& sim, const ExpertOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<Expert> e(new Expert());
  e->arm_ = sim.scene().arm;
  Planner planner(sim, options);
  WLA3_RETURN_IF_ERROR(planner.Run(&e->plan_, &e->stats_));
  return e;
}

const ExpertStep& Expert::At(int t) const {
  return plan_[std::clamp(t, 0, static_cast<int>(plan_.size()) - 1)];
}

}  // namespace wla3::g1sim
