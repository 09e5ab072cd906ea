// The robot client's value types (robot_client.h): the options' check, the counters, the
// report and the names of the files a run writes. No DDS here.
#include "wla3/g1sim/robot_client.h"

#include <algorithm>
#include <iomanip>
#include <map>
#include <sstream>

#include "wla3/g1sim/recorder.h"
#include "wla3/idl/robot_topics.h"

namespace wla3::g1sim {

Status RobotOptions::Validate() const {
  if (tasks.empty() || settings.empty())
    return Status::InvalidArgument("RobotOptions: tasks and settings must not be empty");
  if (episodes < 1) return Status::InvalidArgument("RobotOptions: episodes must be >= 1");
  if (std::string why = idl::NamespaceProblem(ns); !why.empty())
    return Status::InvalidArgument("RobotOptions: namespace '" + ns + "' " + why);
  if (!(refill >= 0 && refill <= 1))
    return Status::InvalidArgument("RobotOptions: refill must be within 0..1");
  WLA3_RETURN_IF_ERROR(MakeBlendRule(blend).status());
  if (chunk_deadline_ms < 1)
    return Status::InvalidArgument("RobotOptions: chunk_deadline_ms must be >= 1");
  if (!(episode_timeout_s > 0))
    return Status::InvalidArgument("RobotOptions: episode_timeout_s must be > 0");
  if (max_steps < 1) return Status::InvalidArgument("RobotOptions: max_steps must be >= 1");
  if (success_hold < 1) return Status::InvalidArgument("RobotOptions: success_hold must be >= 1");
  if (policy_timeout_ms < 1)
    return Status::InvalidArgument("RobotOptions: policy_timeout_ms must be >= 1");
  if (!(max_step_jump > 0) || !(max_jump > 0))
    return Status::InvalidArgument("RobotOptions: max_step_jump and max_jump must be > 0");
  if (result_readers < 0)
    return Status::InvalidArgument("RobotOptions: result_readers must be >= 0");
  if (!(rate_hz >= 0)) return Status::InvalidArgument("RobotOptions: rate_hz must be >= 0");
  if (lockstep && rate_hz > 0)
    return Status::InvalidArgument("RobotOptions: lockstep needs rate_hz 0 (it does not pace)");
  if (lockstep_latency < 0 || lockstep_latency >= kChunkHorizonMax)
    return Status::InvalidArgument("RobotOptions: lockstep_latency must be within 0..29 steps");
  if (video_episodes < 0)
    return Status::InvalidArgument("RobotOptions: video_episodes must be >= 0");
  if (!video_dir.empty()) WLA3_RETURN_IF_ERROR(video.Validate());
  if (!takeover_steps.empty() && takeover_dir.empty())
    return Status::InvalidArgument("RobotOptions: takeover_steps need a takeover_dir");
  if (!takeover_dir.empty()) {
    if (!lockstep)
      return Status::InvalidArgument(
          "RobotOptions: takeovers need lockstep (a takeover stalls the robot)");
    if (takeover_steps.empty())
      return Status::InvalidArgument("RobotOptions: takeover_dir needs takeover_steps");
    for (size_t i = 0; i < takeover_steps.size(); ++i) {
      const int k = takeover_steps[i];
      if (k < 1 || k >= max_steps)
        return Status::InvalidArgument("RobotOptions: takeover step " + std::to_string(k) +
                                       " is not within 1.." + std::to_string(max_steps - 1));
      if (i > 0 && k <= takeover_steps[i - 1])
        return Status::InvalidArgument("RobotOptions: takeover_steps must ascend (" +
                                       std::to_string(takeover_steps[i - 1]) + " then " +
                                       std::to_string(k) + ")");
    }
  }
  return render.Validate();
}

int64_t RobotCounters::rejected_total() const {
  int64_t n = 0;
  for (int64_t r : rejected) n += r;
  return n;
}

std::string RobotCounters::ToString() const {
  std::ostringstream s;
  s << "observations=" << observations << " chunks_received=" << chunks_received
    << " chunks_accepted=" << chunks_accepted << " rejected=" << rejected_total();
  for (int i = 0; i < kNumChunkRejects; ++i)
    s << " rejected_" << ChunkRejectName(static_cast<ChunkReject>(i)) << "=" << rejected[i];
  s << " other_robot=" << other_robot << " other_episode=" << other_episode
    << " unknown_observation=" << unknown_observation << " rerequested=" << rerequested
    << " inbox_overflow=" << inbox_overflow << " wait_ms=" << wait_ms;
  return s.str();
}

std::string RobotReport::SuccessTable() const {
  struct Row {
    uint64_t seed_min = UINT64_MAX, seed_max = 0;
    int n = 0, ok = 0;
  };
  std::map<std::pair<int, int>, Row> rows;
  for (const auto& e : episodes) {
    Row& r = rows[{static_cast<int>(e.task), static_cast<int>(e.setting)}];
    r.seed_min = std::min(r.seed_min, e.seed);
    r.seed_max = std::max(r.seed_max, e.seed);
    ++r.n;
    r.ok += e.success;
  }
  std::ostringstream s;
  s << "| task | setting | seeds | episodes | successes | success rate |\n"
    << "| --- | --- | --- | --- | --- | --- |\n";
  for (const auto& [key, r] : rows)
    s << "| " << TaskName(static_cast<Task>(key.first)) << " | "
      << SettingName(static_cast<Setting>(key.second)) << " | " << r.seed_min << "–" << r.seed_max
      << " | " << r.n << " | " << r.ok << " | " << std::fixed << std::setprecision(1)
      << 100.0 * r.ok / r.n << "% |\n";
  return s.str();
}

double RobotReport::MinTaskRate() const {
  std::map<int, std::pair<int, int>> per_task;
  for (const auto& e : episodes) {
    auto& [n, ok] = per_task[static_cast<int>(e.task)];
    ++n;
    ok += e.success;
  }
  double lo = per_task.empty() ? 0.0 : 1.0;
  for (const auto& [t, v] : per_task) lo = std::min(lo, static_cast<double>(v.second) / v.first);
  return lo;
}

std::string TakeoverFileName(Task task, Setting setting, uint64_t seed, int step) {
  // The recording's own name with the takeover step before the extension.
  EpisodeOptions o;
  o.task = task, o.setting = setting, o.family = Family::kG1, o.seed = seed;
  std::string name = EpisodeFileName(o);
  return name.insert(name.size() - 3, "_t" + std::to_string(step));
}

std::string RolloutVideoName(Task task, Setting setting, uint64_t seed) {
  return std::string(TaskName(task)) + "_" + std::string(SettingName(setting)) + "_" +
         std::to_string(seed) + ".mp4";
}

}  // namespace wla3::g1sim
