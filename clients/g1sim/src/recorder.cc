#include "wla3/g1sim/recorder.h"

#include <cstdio>

#include "wla3/common/hash.h"
#include "wla3/g1sim/episode_rules.h"

namespace wla3::g1sim {
namespace {

// Appends one row to a per-step float array.
void Push(data::Array<float>* a, std::initializer_list<double> v) {
  for (double x : v) a->data.push_back(static_cast<float>(x));
}

// What a recording accumulates step by step (the camera frames, the state and the
// expert's action), and the episode arrays it becomes, per family: the G1 its joints,
// grippers, waist, head and both end poses; the UMI gripper its one end pose and width;
// the human hand frames only.
struct EpisodeArrays {
  data::Array<float> joint, effector, waist, head, end_pos, end_quat, act_joint, act_eff, stamp,
      object;
  std::vector<uint8_t> labels;
  std::map<std::string, data::Array<uint8_t>> images;
  std::map<std::string, data::Array<uint16_t>> depths;
  CameraFrame frame;

  // Step t: the frames of `cams` (with depth when asked), then the state before the
  // expert's `step` is applied, and that action. `umi_arm`: the arm a UMI gripper
  // episode follows.
  Status Record(int t, const Sim& sim, Renderer& renderer, const std::vector<std::string>& cams,
                bool depth, Family family, Arm umi_arm, const ExpertStep& step) {
    for (const auto& c : cams) {
      WLA3_RETURN_IF_ERROR(renderer.Render(c, family, &frame));
      auto& img = images[c].data;
      img.insert(img.end(), frame.rgb.begin(), frame.rgb.end());
      if (depth) {
        auto& d = depths[c].data;
        d.insert(d.end(), frame.depth_mm.begin(), frame.depth_mm.end());
      }
    }
    const NativeVector s = sim.State();
    const auto extra = sim.ExtraState();
    Push(&stamp, {t * sim.control_dt()});
    const Vec3 obj = sim.ObjectPos();
    Push(&object, {obj[0], obj[1], obj[2]});
    labels.push_back(static_cast<uint8_t>(step.label));
    if (family == Family::kG1) {
      for (int i = 0; i < 14; ++i) joint.data.push_back(static_cast<float>(s[i]));
      Push(&effector, {s[14], s[15]});
      Push(&waist, {0.0, extra[0]});  // AgiBot World's waist: pitch (none here), lift
      Push(&head, {extra[1], extra[2]});
      for (Arm arm : {Arm::kLeft, Arm::kRight}) {
        Vec3 p;
        Quat q;
        sim.EndPose(arm, &p, &q);
        Push(&end_pos, {p[0], p[1], p[2]});
        Push(&end_quat, {q[1], q[2], q[3], q[0]});  // MuJoCo's w,x,y,z as x,y,z,w
      }
      for (int i = 0; i < 14; ++i) act_joint.data.push_back(static_cast<float>(step.action[i]));
      Push(&act_eff, {step.action[14], step.action[15]});
    } else if (family == Family::kUmi) {
      Vec3 p;
      Quat q;
      sim.EndPose(umi_arm, &p, &q);
      Push(&end_pos, {p[0], p[1], p[2]});
      Push(&end_quat, {q[1], q[2], q[3], q[0]});  // MuJoCo's w,x,y,z as x,y,z,w
      Push(&effector, {s[14 + static_cast<int>(umi_arm)]});
    }
    return Status::Ok();
  }

  // Moves the arrays into `ep`: T steps, frames of H x W.
  void MoveInto(data::Episode* ep, Family family, size_t T, size_t H, size_t W) {
    auto put = [&](const char* key, data::Array<float>& arr, std::vector<size_t> tail) {
      arr.dims = {T};
      arr.dims.insert(arr.dims.end(), tail.begin(), tail.end());
      ep->arrays[key] = std::move(arr);
    };
    put(data::kTimestamp, stamp, {});
    put(data::kObjectPosition, object, {3});
    if (family == Family::kG1) {
      put(data::kStateJointPosition, joint, {14});
      put(data::kStateEffectorPosition, effector, {2});
      put(data::kStateWaistPosition, waist, {2});
      put(data::kStateHeadPosition, head, {2});
      put(data::kStateEndPosition, end_pos, {2, 3});
      put(data::kStateEndOrientation, end_quat, {2, 4});
      put(data::kActionJointPosition, act_joint, {14});
      put(data::kActionEffectorPosition, act_eff, {2});
    } else if (family == Family::kUmi) {
      put(data::kStateEndPosition, end_pos, {1, 3});
      put(data::kStateEndOrientation, end_quat, {1, 4});
      put(data::kStateEffectorPosition, effector, {1});
    }
    for (auto& [c, img] : images) {
      img.dims = {T, H, W, 3};
      ep->images[c] = std::move(img);
    }
    for (auto& [c, d] : depths) {
      d.dims = {T, H, W};
      ep->depth[c] = std::move(d);
    }
    ep->primitive.dims = {T};
    ep->primitive.data = std::move(labels);
  }
};

}  // namespace

Status EpisodeOptions::Validate() const {
  WLA3_RETURN_IF_ERROR(render.Validate());
  if (max_steps < 10 || max_steps > 100000)
    return Status::InvalidArgument("EpisodeOptions: max_steps must be within 10..100000");
  if (success_hold < 1) return Status::InvalidArgument("EpisodeOptions: success_hold must be >= 1");
  if (!(expert_noise >= 0 && expert_noise <= 3))
    return Status::InvalidArgument("EpisodeOptions: expert_noise must be within 0..3");
  if (takeover_step < 0)
    return Status::InvalidArgument("EpisodeOptions: takeover_step must be >= 0");
  if (partial_steps < 0 || partial_steps > max_steps)
    return Status::InvalidArgument("EpisodeOptions: partial_steps must be within 0..max_steps (" +
                                   std::to_string(max_steps) + ")");
  return Status::Ok();
}

std::string EpisodeFileName(const EpisodeOptions& o) {
  return std::string(TaskName(o.task)) + "_" + std::string(SettingName(o.setting)) + "_" +
         std::string(FamilyName(o.family)) + "_" + std::to_string(o.seed) + ".h5";
}

Expected<EpisodeOutcome> RunExpertEpisode(const EpisodeOptions& o, data::Episode* rec) {
  WLA3_RETURN_IF_ERROR(o.Validate());
  SimOptions so;
  so.model.render_width = o.render.width;
  so.model.render_height = o.render.height;
  WLA3_ASSIGN_OR_RETURN(auto sim, Sim::Create(MakeScene(o.task, o.setting, o.family, o.seed), so));
  Settle(*sim);
  return RunExpertFrom(*sim, o, rec);
}

Expected<EpisodeOutcome> RunExpertFrom(Sim& scene_sim, const EpisodeOptions& o,
                                       data::Episode* rec) {
  WLA3_RETURN_IF_ERROR(o.Validate());
  const SceneSpec& sc = scene_sim.scene();
  if (sc.task != o.task || sc.setting != o.setting || sc.family != o.family || sc.seed != o.seed)
    return Status::InvalidArgument("RunExpertFrom: the options name scene " +
                                   std::string(TaskName(o.task)) + "/" +
                                   std::string(SettingName(o.setting)) + "/" +
                                   std::to_string(o.seed) + ", the simulation is of another");
  Sim* sim = &scene_sim;
  const int64_t takeover_step = o.takeover_step;
  ExpertOptions eo;
  // A recording from the initial scene keeps the noise stream it always had.
  eo.seed =
      takeover_step == 0
          ? o.seed
          : Hash64("takeover/" + std::to_string(o.seed) + "/" + std::to_string(takeover_step));
  eo.noise = o.expert_noise;
  WLA3_ASSIGN_OR_RETURN(auto expert, Expert::Plan(*sim, eo));
  std::unique_ptr<Renderer> renderer;
  if (rec) {
    WLA3_ASSIGN_OR_RETURN(renderer, Renderer::Create(*sim, o.render));
  }

  EpisodeOutcome out;
  out.arm = sim->scene().arm;
  out.expert = expert->stats();
  const int a = static_cast<int>(out.arm);
  const std::string umi_cam = a == 0 ? "hand_left" : "hand_right";
  std::vector<std::string> cams;
  if (o.family == Family::kG1)
    cams = CameraNames();
  else if (o.family == Family::kHuman)
    cams = {"head"};
  else
    cams = {umi_cam};
  const bool depth = o.render.depth && o.family == Family::kG1;

  EpisodeArrays arrays;
  SuccessHold success(o.success_hold);
  const int last_step = o.partial_steps > 0 ? o.partial_steps : o.max_steps;
  for (int t = 0; t < last_step; ++t) {
    const ExpertStep& step = expert->At(t);
    if (rec)
      WLA3_RETURN_IF_ERROR(arrays.Record(t, *sim, *renderer, cams, depth, o.family, out.arm, step));
    sim->Step(step.action);
    out.steps = t + 1;
    // The recorder follows a known plan and records it to its end, so the goal counts
    // only once the plan is done; `run` and `replay` know no plan and count it at once.
    if (success.Observe(t + 1 >= expert->size() && sim->TaskSuccess())) {
      out.success = true;
      break;
    }
  }
  out.partial = !out.success && o.partial_steps > 0;
  if (!rec) return out;

  const size_t T = static_cast<size_t>(out.steps);
  const size_t H = static_cast<size_t>(o.render.height), W = static_cast<size_t>(o.render.width);
  data::Episode& ep = *rec;
  ep = data::Episode{};
  ep.num_steps = out.steps;
  ep.attrs.embodiment = std::string(EmbodimentProfile(o.family));
  ep.attrs.family = std::string(FamilyName(o.family));
  ep.attrs.instruction = Instruction(o.task, o.seed);
  ep.attrs.task = std::string(TaskName(o.task));
  ep.attrs.setting = std::string(SettingName(o.setting));
  ep.attrs.arm = std::string(ArmName(out.arm));
  ep.attrs.fps = 1.0 / sim->control_dt();
  ep.attrs.success = out.success;
  ep.attrs.partial = out.partial;
  ep.attrs.takeover_step = takeover_step;
  ep.attrs.seed = static_cast<int64_t>(o.seed);
  arrays.MoveInto(&ep, o.family, T, H, W);
  ep.primitive_names = PrimitiveNames();
  return out;
}

}  // namespace wla3::g1sim
