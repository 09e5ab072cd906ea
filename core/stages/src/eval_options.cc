#include "eval_options.h"

#include <cstdlib>

#include "g1_catalogue.h"
#include "wla3/stages/stage.h"

namespace wla3::stages {
namespace {

// The option takeover_steps: "" (none) or ascending control steps "30,60,90".
Expected<std::vector<int>> ParseTakeoverSteps(const std::string& text) {
  std::vector<int> steps;
  if (text == "all") return Status::InvalidArgument("eval: takeover_steps: name the steps");
  for (const std::string& item : SplitList(text, {})) {
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || v < 1 || v > 100000)
      return Status::InvalidArgument("eval: takeover_steps: '" + item +
                                     "' is not a control step within 1..100000");
    if (!steps.empty() && v <= steps.back())
      return Status::InvalidArgument("eval: takeover_steps must ascend ('" + text + "')");
    steps.push_back(static_cast<int>(v));
  }
  return steps;
}

bool Overlap(uint64_t a, int na, uint64_t b, int nb) {
  return na > 0 && nb > 0 && a < b + static_cast<uint64_t>(nb) && b < a + static_cast<uint64_t>(na);
}

}  // namespace

std::string SeedRange(uint64_t first, int n) {
  return std::to_string(first) + "–" + std::to_string(first + static_cast<uint64_t>(n) - 1);
}

Expected<EvalOptions> EvalOptions::FromStage(const jobs::StageOptions& so,
                                             const std::string& artifact_dir) {
  EvalOptions o;
  o.policy = so.GetString("policy");
  o.checkpoint = o.policy == "gpm" ? ResolvePath(artifact_dir, so.GetString("checkpoint")) : "";
  o.tasks = SplitList(so.GetString("tasks"), kAllTasks);
  o.settings = SplitList(so.GetString("settings"), kAllSettings);
  o.episodes = static_cast<int>(so.GetInt("episodes"));
  o.seed = static_cast<uint64_t>(so.GetInt("seed"));
  o.fit_episodes = static_cast<int>(so.GetInt("fit_episodes"));
  o.fit_seed = static_cast<uint64_t>(so.GetInt("fit_seed"));
  o.select_from = ResolvePath(artifact_dir, so.GetString("select_from"));
  o.select_episodes = static_cast<int>(so.GetInt("select_episodes"));
  o.select_seed = static_cast<uint64_t>(so.GetInt("select_seed"));
  o.flow_steps = static_cast<int>(so.GetInt("flow_steps"));
  o.noise_scale = so.GetFloat("noise_scale");
  o.rtc = so.GetBool("rtc");
  o.max_steps = static_cast<int>(so.GetInt("max_steps"));
  o.episode_timeout_s = so.GetFloat("episode_timeout_s");
  o.rate_hz = so.GetFloat("rate_hz");
  o.lockstep = so.GetBool("lockstep");
  o.lockstep_latency_steps = static_cast<int>(so.GetInt("lockstep_latency_steps"));
  o.refill = so.GetFloat("refill");
  o.blend = so.GetString("blend");
  o.image_size = static_cast<int>(so.GetInt("image_size"));
  o.videos = static_cast<int>(so.GetInt("videos"));
  o.takeover_text = so.GetString("takeover_steps");
  o.policy_timeout_ms = so.GetInt("policy_timeout_ms");
  o.start_timeout_ms = so.GetInt("start_timeout_ms");
  o.gather_timeout_ms = so.GetInt("gather_timeout_ms");

  if (o.lockstep && o.rate_hz > 0)
    return Status::InvalidArgument("eval: lockstep needs rate_hz 0 (the robot waits, unpaced)");
  WLA3_ASSIGN_OR_RETURN(o.takeover_steps, ParseTakeoverSteps(o.takeover_text));
  if (!o.takeover_steps.empty() && !o.lockstep)
    return Status::InvalidArgument(
        "eval: takeover_steps need lockstep (a takeover stalls the robot)");
  if (!o.takeover_steps.empty() && o.fit_episodes == 0)
    return Status::InvalidArgument(
        "eval: takeover_steps take over the fit cells (training seeds): set fit_episodes");
  if (!o.select_from.empty()) {
    if (o.policy != "gpm") return Status::InvalidArgument("eval: select_from needs policy gpm");
    // Validation seeds are scene seeds of the training distribution (standard setting)
    // that are neither evaluation nor fit seeds.
    if (Overlap(o.select_seed, o.select_episodes, o.seed, o.episodes) ||
        Overlap(o.select_seed, o.select_episodes, o.fit_seed, o.fit_episodes))
      return Status::InvalidArgument(
          "eval: the validation seeds " + SeedRange(o.select_seed, o.select_episodes) +
          " (select_seed, select_episodes) overlap the evaluation seeds " +
          SeedRange(o.seed, o.episodes) +
          (o.fit_episodes > 0 ? " or the fit seeds " + SeedRange(o.fit_seed, o.fit_episodes) : ""));
  }
  return o;
}

}  // namespace wla3::stages
