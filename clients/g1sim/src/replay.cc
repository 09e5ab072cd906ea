#include "wla3/g1sim/replay.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <iomanip>
#include <optional>
#include <sstream>
#include <vector>

#include "wla3/common/check.h"
#include "wla3/data/episode.h"
#include "wla3/g1sim/episode_rules.h"
#include "wla3/g1sim/sim.h"

namespace wla3::g1sim {
namespace {

// The native vector as the file splits it: arm joints, then gripper widths.
constexpr size_t kJoints = size_t{2} * kArmJoints;
constexpr size_t kGrippers = kNativeDim - kJoints;

using ChunkRows = std::array<std::array<float, kChunkDimMax>, kChunkHorizonMax>;
using ChunkMask = std::array<std::array<bool, kChunkDimMax>, kChunkHorizonMax>;

// Reads a per-step float array of `cols` columns and checks its shape.
Expected<std::vector<float>> ReadRows(const data::EpisodeReader& r, const char* key, size_t cols) {
  WLA3_ASSIGN_OR_RETURN(data::Array<float> a, r.ReadFloat(key));
  const std::vector<size_t> want = {static_cast<size_t>(r.num_steps()), cols};
  if (a.dims != want) {
    std::ostringstream why;
    why << r.path() << ": dataset '" << key << "' has shape (";
    for (size_t i = 0; i < a.dims.size(); ++i) why << (i ? "," : "") << a.dims[i];
    why << "), want (" << want[0] << "," << want[1] << ")";
    return Status::InvalidArgument(why.str());
  }
  return std::move(a.data);
}

// The native vector of step t from the recorded joint (T×14) and effector (T×2) rows.
std::array<float, kNativeDim> NativeRow(const std::vector<float>& joint,
                                        const std::vector<float>& effector, int t) {
  std::array<float, kNativeDim> v{};
  std::copy_n(joint.begin() + static_cast<size_t>(t) * kJoints, kJoints, v.begin());
  std::copy_n(effector.begin() + static_cast<size_t>(t) * kGrippers, kGrippers,
              v.begin() + kJoints);
  return v;
}

}  // namespace

Status ReplayOptions::Validate() const {
  if (horizon < 1 || horizon > kChunkHorizonMax)
    return Status::InvalidArgument("ReplayOptions: horizon must be within 1..30");
  if (!(refill >= 0 && refill <= 1))
    return Status::InvalidArgument("ReplayOptions: refill must be within 0..1");
  if (success_hold < 1) return Status::InvalidArgument("ReplayOptions: success_hold must be >= 1");
  return MakeBlendRule(blend).status();
}

Expected<ReplayResult> ReplayEpisodeFile(const std::string& path, const ReplayOptions& o) {
  WLA3_RETURN_IF_ERROR(o.Validate());
  WLA3_ASSIGN_OR_RETURN(data::EpisodeReader reader, data::EpisodeReader::Open(path));
  const data::EpisodeAttributes& attrs = reader.attributes();
  if (attrs.family != FamilyName(Family::kG1))
    return Status::InvalidArgument(path + ": family '" + attrs.family +
                                   "' cannot be replayed: only g1 episodes record the robot's "
                                   "actions");
  ReplayResult r;
  r.path = path;
  auto task = ParseTask(attrs.task);
  if (!task.ok()) return task.status().WithContext(path + ": attribute 'task'");
  auto setting = ParseSetting(attrs.setting);
  if (!setting.ok()) return setting.status().WithContext(path + ": attribute 'setting'");
  if (attrs.seed < 0)
    return Status::InvalidArgument(path + ": seed " + std::to_string(attrs.seed) + " is negative");
  if (reader.num_steps() < 1) return Status::InvalidArgument(path + ": the episode has no steps");
  r.task = *task;
  r.setting = *setting;
  r.seed = static_cast<uint64_t>(attrs.seed);
  r.steps = reader.num_steps();
  r.recorded_success = attrs.success;
  WLA3_ASSIGN_OR_RETURN(auto act_joint, ReadRows(reader, data::kActionJointPosition, kJoints));
  WLA3_ASSIGN_OR_RETURN(auto act_eff, ReadRows(reader, data::kActionEffectorPosition, kGrippers));
  WLA3_ASSIGN_OR_RETURN(auto state_joint, ReadRows(reader, data::kStateJointPosition, kJoints));
  WLA3_ASSIGN_OR_RETURN(auto state_eff, ReadRows(reader, data::kStateEffectorPosition, kGrippers));

  // The recording's camera size: it sizes the model's offscreen buffer, part of the MJCF.
  SimOptions so;
  const std::vector<std::string> cams = reader.Cameras();
  if (!cams.empty()) {
    WLA3_ASSIGN_OR_RETURN(auto shape,
                          reader.Shape(std::string(data::kImagesGroup) + "/" + cams[0]));
    if (shape.size() == 4) {
      so.model.render_height = static_cast<int>(shape[1]);
      so.model.render_width = static_cast<int>(shape[2]);
    }
  }
  auto sim = Sim::Create(MakeScene(r.task, r.setting, Family::kG1, r.seed), so);
  if (!sim.ok()) return sim.status().WithContext(path);
  Sim& s = **sim;
  Settle(s);

  WLA3_ASSIGN_OR_RETURN(auto blend, MakeBlendRule(o.blend));
  ActionQueue queue(kNativeDim, std::move(blend));
  ChunkLimits limits;
  limits.dim = kNativeDim;
  limits.low.assign(s.Low().begin(), s.Low().end());
  limits.high.assign(s.High().begin(), s.High().end());
  SuccessHold success(o.success_hold);
  // The chunk arrays as the IDL carries them: float actions, the leading 16 marked valid.
  ChunkRows rows{};
  ChunkMask valid{};
  for (auto& row : valid) std::fill_n(row.begin(), kNativeDim, true);
  uint64_t seq = 0;
  for (int t = 0; t < r.steps; ++t) {
    const NativeVector state = s.State();
    const auto recorded = NativeRow(state_joint, state_eff, t);
    for (int j = 0; j < kNativeDim; ++j)
      r.max_state_deviation = std::max(r.max_state_deviation, std::abs(state[j] - recorded[j]));
    if (queue.NeedsRefill(t, o.refill)) {
      ChunkView v;
      v.seq = v.obs_seq = ++seq;
      v.obs_step = static_cast<uint32_t>(t);
      v.horizon = std::min(o.horizon, r.steps - t);
      v.action_dim = kNativeDim;
      v.actions = &rows;
      v.valid = &valid;
      for (int i = 0; i < v.horizon; ++i) {
        const auto a = NativeRow(act_joint, act_eff, t + i);
        std::copy(a.begin(), a.end(), rows[i].begin());
      }
      ChunkCheck check = CheckChunk(v, limits);
      if (!check.chunk) {
        r.rejected = "chunk for step " + std::to_string(t) + " (" +
                     std::string(ChunkRejectName(check.reason)) + "): " + check.detail;
        break;
      }
      queue.Push(*check.chunk, t);
    }
    std::optional<std::vector<double>> a = queue.Pop(t);
    // A refill is pushed whenever the queue is empty and every chunk starts at its own
    // step, so the queue always holds step t here.
    WLA3_CHECK(a.has_value()) << "no queued action for step " << t;
    NativeVector act{};
    std::copy(a->begin(), a->end(), act.begin());
    s.Step(act);
    r.replayed_steps = t + 1;
    // `run` ends the episode here; the replay goes on to the end of the recording so the
    // whole recorded state is compared.
    if (!r.replayed_success && success.Observe(s.TaskSuccess())) {
      r.replayed_success = true;
      r.success_step = t + 1;
    }
  }
  return r;
}

std::string ReplayLine(const ReplayResult& r) {
  std::ostringstream line;
  line << "replay " << r.path << " task " << TaskName(r.task) << " setting "
       << SettingName(r.setting) << " seed " << r.seed << " steps " << r.steps
       << " recorded_success " << (r.recorded_success ? 1 : 0) << " replayed_success "
       << (r.replayed_success ? 1 : 0) << " success_step " << r.success_step << " max_state_dev "
       << std::scientific << std::setprecision(2) << r.max_state_deviation << " "
       << (r.Agrees() ? "agree" : "DIFFERS");
  if (!r.rejected.empty()) line << " rejected: " << r.rejected;
  return line.str();
}

}  // namespace wla3::g1sim
