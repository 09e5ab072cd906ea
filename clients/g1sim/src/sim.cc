#include "wla3/g1sim/sim.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <mutex>
#include <string>

#include "sim_impl.h"
#include "wla3/common/check.h"
#include "wla3/common/log.h"

namespace wla3::g1sim {
namespace {

// MuJoCo warnings go to the wla3 log (stderr) instead of MUJOCO_LOG.TXT in the working
// directory.
void LogMujocoWarning(const char* msg) { WLA3_LOG(kWarning, "mujoco") << msg; }

mjModel* LoadFromString(const std::string& xml, std::string* error) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* kName = "wla3_g1_scene.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), kName, static_cast<int>(xml.size())) != 0) {
    *error = "cannot allocate the in-memory model file";
    return nullptr;
  }
  const int idx = mj_findFileVFS(vfs.get(), kName);
  std::memcpy(vfs->filedata[idx], xml.data(), xml.size());
  char err[1000] = "";
  mjModel* m = mj_loadXML(kName, vfs.get(), err, sizeof(err));
  mj_deleteFileVFS(vfs.get(), kName);
  if (!m) *error = err;
  return m;
}

int Id(const mjModel* m, int type, const std::string& name) {
  const int id = mj_name2id(m, type, name.c_str());
  WLA3_CHECK_GE(id, 0) << "model element '" << name << "' missing";
  return id;
}

// Home posture of one arm (j1..j7): elbow bent, hand above the table pointing down.
constexpr double kHome[7] = {-0.45, 0.12, 0.0, -1.9, 0.0, 2.35, 0.0};

}  // namespace

Status SimOptions::Validate() const {
  WLA3_RETURN_IF_ERROR(model.Validate());
  if (!(control_hz >= 1 && control_hz <= 1000))
    return Status::InvalidArgument("SimOptions: control_hz must be within 1..1000");
  const double ratio = 1.0 / (control_hz * model.timestep);
  if (std::fabs(ratio - std::round(ratio)) > 1e-6 || ratio < 1)
    return Status::InvalidArgument(
        "SimOptions: 1/control_hz must be a whole number of physics timesteps");
  return Status::Ok();
}

void SetArmJoints(const Sim::Impl& s, mjData* d, const NativeVector& q) {
  for (int i = 0; i < 14; ++i) d->qpos[s.joint_qpos[i]] = q[i];
  mj_kinematics(s.m, d);
}

Sim::Sim(const SceneSpec& scene, const SimOptions& options)
    : scene_(scene), options_(options), impl_(std::make_unique<Impl>()) {}
Sim::~Sim() = default;

Expected<std::unique_ptr<Sim>> Sim::Create(const SceneSpec& scene, const SimOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  static std::once_flag log_once;
  std::call_once(log_once, [] { mju_user_warning = LogMujocoWarning; });
  std::unique_ptr<Sim> sim(new Sim(scene, options));
  Impl& s = *sim->impl_;
  std::string error;
  s.m = LoadFromString(BuildMjcf(scene, options.model), &error);
  if (!s.m) return Status::Internal("g1sim: the scene model does not compile: " + error);
  s.d = mj_makeData(s.m);
  s.substeps = static_cast<int>(std::lround(1.0 / (options.control_hz * s.m->opt.timestep)));
  const mjModel* m = s.m;
  for (int a = 0; a < 2; ++a) {
    const std::string p = a == 0 ? "l" : "r";
    for (int j = 0; j < 7; ++j) {
      const std::string name = p + "_j" + std::to_string(j + 1);
      const int jid = Id(m, mjOBJ_JOINT, name);
      s.joint_qpos[a * 7 + j] = m->jnt_qposadr[jid];
      s.joint_act[a * 7 + j] = Id(m, mjOBJ_ACTUATOR, name);
      s.low[a * 7 + j] = m->jnt_range[2 * jid];
      s.high[a * 7 + j] = m->jnt_range[2 * jid + 1];
      s.home[a * 7 + j] = kHome[j] * ((j == 1 || j == 2 || j == 4 || j == 6) && a == 1 ? -1 : 1);
    }
    for (int f = 0; f < 2; ++f) {
      const std::string fn = p + "_finger_" + (f == 0 ? "a" : "b");
      s.finger_qpos[a][f] = m->jnt_qposadr[Id(m, mjOBJ_JOINT, fn)];
      s.finger_act[a][f] = Id(m, mjOBJ_ACTUATOR, fn);
      s.pad_geom[a][f] = Id(m, mjOBJ_GEOM, p + "_pad_" + (f == 0 ? "a" : "b"));
    }
    s.hand_body[a] = Id(m, mjOBJ_BODY, p + "_hand");
    s.tcp_site[a] = Id(m, mjOBJ_SITE, p + "_tcp");
    s.weld[a] = Id(m, mjOBJ_EQUALITY, "grasp_" + p);
    s.low[14 + a] = 0;
    s.high[14 + a] = kGripperOpen;
    s.home[14 + a] = kGripperOpen;
  }
  s.object_body = Id(m, mjOBJ_BODY, "object");
  s.object_geom = Id(m, mjOBJ_GEOM, "object");
  const int oj = Id(m, mjOBJ_JOINT, "object");
  s.object_qpos = m->jnt_qposadr[oj];
  s.object_dof = m->jnt_dofadr[oj];
  for (int i = 0; i < 7; ++i) s.object_qpos0[i] = m->qpos0[s.object_qpos + i];
  s.lift_qpos = m->jnt_qposadr[Id(m, mjOBJ_JOINT, "lift")];
  s.head_yaw_qpos = m->jnt_qposadr[Id(m, mjOBJ_JOINT, "head_yaw")];
  s.head_pitch_qpos = m->jnt_qposadr[Id(m, mjOBJ_JOINT, "head_pitch")];
  s.lift_act = Id(m, mjOBJ_ACTUATOR, "lift");
  s.head_yaw_act = Id(m, mjOBJ_ACTUATOR, "head_yaw");
  s.head_pitch_act = Id(m, mjOBJ_ACTUATOR, "head_pitch");
  sim->Reset();
  return sim;
}

void Sim::Reset() {
  Impl& s = *impl_;
  mj_resetData(s.m, s.d);
  for (int i = 0; i < 14; ++i) s.d->qpos[s.joint_qpos[i]] = s.home[i];
  for (int a = 0; a < 2; ++a) {
    for (int f = 0; f < 2; ++f) s.d->qpos[s.finger_qpos[a][f]] = kGripperOpen / 2;
    s.m->eq_active[s.weld[a]] = 0;
    s.welded[a] = false;
  }
  s.d->qpos[s.lift_qpos] = scene_.lift;
  s.d->qpos[s.head_yaw_qpos] = scene_.head_yaw;
  s.d->qpos[s.head_pitch_qpos] = scene_.head_pitch;
  s.d->ctrl[s.lift_act] = scene_.lift;
  s.d->ctrl[s.head_yaw_act] = scene_.head_yaw;
  s.d->ctrl[s.head_pitch_act] = scene_.head_pitch;
  NativeVector home = s.home;
  for (int i = 0; i < 14; ++i) s.d->ctrl[s.joint_act[i]] = home[i];
  for (int a = 0; a < 2; ++a)
    for (int f = 0; f < 2; ++f) s.d->ctrl[s.finger_act[a][f]] = kGripperOpen / 2;
  mj_forward(s.m, s.d);
  step_ = 0;
}

Status Sim::CopyStateFrom(const Sim& other) {
  Impl& s = *impl_;
  const Impl& o = *other.impl_;
  const SceneSpec& a = scene_;
  const SceneSpec& b = other.scene_;
  if (a.task != b.task || a.setting != b.setting || a.family != b.family || a.seed != b.seed)
    return Status::InvalidArgument(
        "Sim::CopyStateFrom: the other simulation is of scene " + std::string(TaskName(b.task)) +
        "/" + std::string(SettingName(b.setting)) + "/" + std::to_string(b.seed) +
        ", this one of " + std::string(TaskName(a.task)) + "/" +
        std::string(SettingName(a.setting)) + "/" + std::to_string(a.seed));
  if (s.m->nq != o.m->nq || s.m->nv != o.m->nv || s.m->nu != o.m->nu || s.m->na != o.m->na ||
      s.m->nbody != o.m->nbody || s.m->ncam != o.m->ncam || s.m->neq != o.m->neq)
    return Status::InvalidArgument(
        "Sim::CopyStateFrom: the models differ in size (built with other options)");
  mj_copyData(s.d, s.m, o.d);
  // The grasp welds live in the model (their activation and the held pose).
  for (int arm = 0; arm < 2; ++arm) {
    s.m->eq_active[s.weld[arm]] = o.m->eq_active[o.weld[arm]];
    mju_copy(s.m->eq_data + mjNEQDATA * s.weld[arm], o.m->eq_data + mjNEQDATA * o.weld[arm],
             mjNEQDATA);
    s.welded[arm] = o.welded[arm];
  }
  step_ = other.step_;
  return Status::Ok();
}

void Sim::Step(const NativeVector& action) {
  Impl& s = *impl_;
  for (int i = 0; i < 14; ++i) {
    const double v = std::isfinite(action[i]) ? action[i] : s.d->ctrl[s.joint_act[i]];
    s.d->ctrl[s.joint_act[i]] = std::clamp(v, s.low[i], s.high[i]);
  }
  for (int a = 0; a < 2; ++a) {
    const double w = std::isfinite(action[14 + a]) ? action[14 + a] : kGripperOpen;
    const double half = std::clamp(w, 0.0, kGripperOpen) / 2;
    for (int f = 0; f < 2; ++f) s.d->ctrl[s.finger_act[a][f]] = half;
  }
  for (int k = 0; k < s.substeps; ++k) {
    mj_step(s.m, s.d);
    UpdateGrasp(0);
    UpdateGrasp(1);
  }
  ++step_;
}

void Sim::UpdateGrasp(int a) {
  Impl& s = *impl_;
  mjData* d = s.d;
  const double target = d->ctrl[s.finger_act[a][0]];
  if (s.welded[a]) {
    // Opening the hand releases the object at once.
    const double q = 0.5 * (d->qpos[s.finger_qpos[a][0]] + d->qpos[s.finger_qpos[a][1]]);
    if (target > q + 0.004) {
      s.m->eq_active[s.weld[a]] = 0;
      s.welded[a] = false;
    }
    return;
  }
  // Engage only while the fingers are driven closed (target inside the measured
  // opening) and both pads touch the object.
  bool closing = true;
  for (int f = 0; f < 2; ++f) closing &= target < d->qpos[s.finger_qpos[a][f]] - 0.002;
  if (!closing) return;
  bool touch[2] = {false, false};
  for (int i = 0; i < d->ncon; ++i) {
    const mjContact& c = d->contact[i];
    const int other = c.geom1 == s.object_geom ? c.geom2 : c.geom2 == s.object_geom ? c.geom1 : -1;
    if (other < 0) continue;
    for (int f = 0; f < 2; ++f) touch[f] |= other == s.pad_geom[a][f];
  }
  if (!(touch[0] && touch[1])) return;
  // Hold the object where it is now: relpose = pose of the object in the hand frame.
  const int h = s.hand_body[a], o = s.object_body;
  mjtNum hq_inv[4], rel_pos[3], rel_quat[4], diff[3];
  mju_negQuat(hq_inv, d->xquat + 4 * h);
  mju_sub3(diff, d->xpos + 3 * o, d->xpos + 3 * h);
  mju_rotVecQuat(rel_pos, diff, hq_inv);
  mju_mulQuat(rel_quat, hq_inv, d->xquat + 4 * o);
  mjtNum* data = s.m->eq_data + mjNEQDATA * s.weld[a];
  mju_zero3(data);  // anchor at body2's origin
  mju_copy3(data + 3, rel_pos);
  mju_copy4(data + 6, rel_quat);
  data[10] = 1;  // torque scale
  s.m->eq_active[s.weld[a]] = 1;
  s.welded[a] = true;
}

NativeVector Sim::State() const {
  const Impl& s = *impl_;
  NativeVector v{};
  for (int i = 0; i < 14; ++i) v[i] = s.d->qpos[s.joint_qpos[i]];
  for (int a = 0; a < 2; ++a)
    v[14 + a] = s.d->qpos[s.finger_qpos[a][0]] + s.d->qpos[s.finger_qpos[a][1]];
  return v;
}

std::array<double, 3> Sim::ExtraState() const {
  const Impl& s = *impl_;
  return {s.d->qpos[s.lift_qpos], s.d->qpos[s.head_yaw_qpos], s.d->qpos[s.head_pitch_qpos]};
}

NativeVector Sim::HomeAction() const { return impl_->home; }
const NativeVector& Sim::Low() const { return impl_->low; }
const NativeVector& Sim::High() const { return impl_->high; }

void Sim::EndPose(Arm arm, Vec3* pos, Quat* quat) const {
  const Impl& s = *impl_;
  const int a = static_cast<int>(arm);
  const mjtNum* p = s.d->site_xpos + 3 * s.tcp_site[a];
  *pos = {p[0], p[1], p[2]};
  mjtNum q[4];
  mju_mat2Quat(q, s.d->site_xmat + 9 * s.tcp_site[a]);
  *quat = {q[0], q[1], q[2], q[3]};
}

Vec3 Sim::ObjectPos() const {
  const mjtNum* p = impl_->d->xpos + 3 * impl_->object_body;
  return {p[0], p[1], p[2]};
}
Quat Sim::ObjectQuat() const {
  const mjtNum* q = impl_->d->xquat + 4 * impl_->object_body;
  return {q[0], q[1], q[2], q[3]};
}
bool Sim::Grasped(Arm arm) const { return impl_->welded[static_cast<int>(arm)]; }

bool Sim::TaskSuccess() const {
  const Impl& s = *impl_;
  if (s.welded[0] || s.welded[1]) return false;
  const Vec3 p = ObjectPos();
  const mjtNum* v = s.d->qvel + s.object_dof;
  if (std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) > 0.05) return false;
  const SceneSpec& sc = scene_;
  const double top = Geometry::kTableTop;
  switch (sc.task) {
    case Task::kBook: {
      const double pitch = Geometry::kRackSlotWidth + 0.01;
      const double slot_y = sc.rack_pos[1] + (sc.rack_slot - 1) * pitch;
      // Upright: the book's local z axis stays close to the world's.
      const Quat q = ObjectQuat();
      const double up = 1 - 2 * (q[1] * q[1] + q[2] * q[2]);
      return std::fabs(p[0] - sc.rack_pos[0]) < Geometry::kRackHalfX &&
             std::fabs(p[1] - slot_y) < Geometry::kRackSlotWidth / 2 &&
             p[2] < top + 0.012 + sc.object_half[2] + 0.02 && up > 0.8;
    }
    case Task::kTrash:
      return std::fabs(p[0] - sc.bin_pos[0]) < Geometry::kBinHalf &&
             std::fabs(p[1] - sc.bin_pos[1]) < Geometry::kBinHalf &&
             p[2] < top + Geometry::kBinWall;
    default:
      return std::fabs(p[0] - sc.shelf_pos[0]) < Geometry::kShelfHalfX &&
             std::fabs(p[1] - sc.shelf_pos[1]) < Geometry::kShelfHalfY && p[2] > sc.shelf_pos[2] &&
             p[2] < sc.shelf_pos[2] + 0.08;
  }
}

}  // namespace wla3::g1sim
