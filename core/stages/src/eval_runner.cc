#include "eval_runner.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <memory>
#include <optional>
#include <sstream>
#include <thread>

#include "child_process.h"
#include "wla3/common/domain_lock.h"
#include "wla3/common/hash.h"

namespace wla3::stages {
namespace {

using json = nlohmann::json;

int64_t Successes(const std::vector<EvalEpisode>& episodes) {
  return std::count_if(episodes.begin(), episodes.end(),
                       [](const EvalEpisode& e) { return e.success; });
}

// Starts the policy service of these cells (the scripted expert, or wla3-policy on the
// checkpoint or the zero policy) on DDS domain `d`, its output in `log`, and waits
// (bounded by start_timeout_ms, cancellable) until it says it is ready.
Expected<std::unique_ptr<Child>> StartPolicyService(StageContext& ctx, const EvalOptions& o,
                                                    const EvalPolicy& policy, const std::string& d,
                                                    const std::string& log) {
  std::unique_ptr<Child> server;
  std::string ready;
  if (policy.kind == "expert") {
    WLA3_ASSIGN_OR_RETURN(server,
                          Child::Spawn(BinDir() + "/wla3-g1sim",
                                       {"--domain", d, "--profile", "local", "expert-serve"}, log));
    ready = "expert-serve ready";
  } else {
    // Rejected chunks are logged at info: the log then says why a robot got nothing
    // to execute.
    std::vector<std::string> args = {"--domain",     d,
                                     "--profile",    "local",
                                     "--flow-steps", std::to_string(o.flow_steps),
                                     "--rtc",        o.rtc ? "on" : "off",
                                     "--seed",       std::to_string(o.seed),
                                     "--log-level",  "info"};
    if (policy.kind == "zero") {
      args.insert(args.end(), {"--policy", "zero"});
    } else {
      args.insert(args.end(), {"--checkpoint", policy.checkpoint, "--noise-scale",
                               std::to_string(o.noise_scale)});
    }
    WLA3_ASSIGN_OR_RETURN(server, Child::Spawn(BinDir() + "/wla3-policy", args, log));
    ready = "wla3-policy ready";
  }
  const Deadline start_by = Deadline::InMillis(o.start_timeout_ms);
  while (server->Output().find(ready) == std::string::npos) {
    if (server->Poll())
      return Status::FailedPrecondition("eval: the policy service exited with " +
                                        std::to_string(*server->Poll()) + ": " + server->Tail());
    if (start_by.Expired())
      return Status::Timeout("eval: the policy service was not ready within " +
                             std::to_string(o.start_timeout_ms) + " ms");
    if (!ctx.cancel->SleepFor(std::chrono::milliseconds(50)))
      return Status::Cancelled("eval: cancelled while starting the policy service");
  }
  return server;
}

// The arguments of `wla3-g1sim run` for one cell on domain `d`: the cell, the robot's
// bounds, how it asks and blends, lockstep, and videos and takeovers where they apply
// (the evaluation proper only, `tag` empty).
std::vector<std::string> RobotArgs(const StageContext& ctx, const EvalOptions& o, const EvalCell& c,
                                   const std::string& d, const std::string& tag) {
  std::vector<std::string> robot_args = {"--domain", d, "--profile", "local", "run"};
  // The cell, then the robot's bounds.
  robot_args.insert(robot_args.end(),
                    {"--task", c.task, "--setting", c.setting, "--episodes",
                     std::to_string(c.episodes), "--seed", std::to_string(c.seed)});
  robot_args.insert(
      robot_args.end(),
      {"--robot-id", "eval-" + ctx.attempt.attempt_id + "-r" + std::to_string(ctx.attempt.rank),
       "--rate-hz", std::to_string(o.rate_hz), "--max-steps", std::to_string(o.max_steps),
       "--episode-timeout-s", std::to_string(o.episode_timeout_s), "--size",
       std::to_string(o.image_size), "--policy-timeout-ms", std::to_string(o.policy_timeout_ms)});
  // How often the robot asks, and how overlapping chunks combine (eval refill, blend).
  robot_args.insert(robot_args.end(), {"--refill", std::to_string(o.refill), "--blend", o.blend});
  if (o.lockstep) {
    robot_args.insert(robot_args.end(), {"--lockstep", "--lockstep-latency",
                                         std::to_string(o.lockstep_latency_steps)});
  }
  // Videos of the evaluation proper, not of checkpoint selection or the fit cells.
  if (o.videos > 0 && tag.empty() && !c.fit) {
    robot_args.insert(robot_args.end(), {"--video", ctx.attempt.artifact_dir + "/videos",
                                         "--video-episodes", std::to_string(o.videos)});
  }
  // Expert takeovers (DAgger data) on the training seeds only.
  if (!o.takeover_steps.empty() && tag.empty() && c.fit) {
    robot_args.insert(robot_args.end(), {"--takeover", ctx.attempt.artifact_dir + "/takeover",
                                         "--takeover-steps", o.takeover_text});
  }
  return robot_args;
}

}  // namespace

Expected<EvalRun> RunEvalCells(StageContext& ctx, const EvalOptions& o, const EvalPolicy& policy,
                               const std::vector<EvalCell>& cells, const std::string& tag,
                               EvalProgress* progress) {
  EvalRun run;
  if (cells.empty()) return run;
  const std::string bin = BinDir();
  WLA3_ASSIGN_OR_RETURN(const std::string rank_dir, ctx.RankDir());
  // A domain no other eval rank, job or test of this user holds, until the cells end.
  auto domain = DomainLock::TakeFree(Hash64(ctx.attempt.attempt_id + "/" + tag) ^ ::getpid());
  if (!domain.ok()) return domain.status().WithContext("eval");
  const std::string d = std::to_string(domain->domain());
  WLA3_ASSIGN_OR_RETURN(std::unique_ptr<Child> server,
                        StartPolicyService(ctx, o, policy, d, rank_dir + "/" + tag + "policy.log"));
  int64_t episodes = 0;
  for (const EvalCell& c : cells) episodes += c.episodes;
  ctx.reporter->Log("eval rank " + std::to_string(ctx.attempt.rank) +
                    (tag.empty() ? "" : " (" + tag.substr(0, tag.size() - 1) + ")") + ": " +
                    (policy.kind == "gpm" ? policy.checkpoint : policy.kind) + " on DDS domain " +
                    d + ", " + std::to_string(cells.size()) + " cells, " +
                    std::to_string(episodes) + " episodes");
  int cell_index = 0;
  for (const EvalCell& c : cells) {
    const std::string log = rank_dir + "/" + tag + "run-" + std::to_string(cell_index++) + "-" +
                            c.task + "-" + c.setting + ".log";
    const std::vector<std::string> robot_args = RobotArgs(ctx, o, c, d, tag);
    WLA3_ASSIGN_OR_RETURN(auto robot, Child::Spawn(bin + "/wla3-g1sim", robot_args, log));
    const Deadline bound = Deadline::InMillis(
        static_cast<int64_t>(c.episodes * (o.episode_timeout_s + 10) * 1000) + 60000);
    std::vector<EvalEpisode> cell;
    auto harvest = [&] {
      cell.clear();
      std::istringstream out(robot->Output());
      std::string line;
      EvalEpisode e;
      while (std::getline(out, line))
        if (ParseEpisodeLine(line, &e)) {
          e.fit = c.fit;
          cell.push_back(e);
        }
      const int64_t done = progress->done + static_cast<int64_t>(cell.size());
      const int64_t successes = progress->successes + Successes(cell);
      ctx.reporter->Progress(
          done, progress->total,
          {{"successes", static_cast<double>(successes)},
           {"success_rate", done > 0 ? static_cast<double>(successes) / done : 0.0}});
    };
    std::optional<int> rc;
    while (!(rc = robot->Poll())) {
      if (bound.Expired())
        return Status::Timeout("eval: " + c.task + "/" + c.setting +
                               " did not finish in time: " + robot->Tail());
      if (server->Poll())
        return Status::Unavailable("eval: the policy service died (exit " +
                                   std::to_string(*server->Poll()) + "): " + server->Tail());
      if (!ctx.cancel->SleepFor(std::chrono::milliseconds(200)))
        return Status::Cancelled("eval: cancelled during " + c.task + "/" + c.setting);
      harvest();
    }
    harvest();
    if (*rc != 0 && *rc != 1) {
      // The robot gave up (no usable chunk within policy_timeout_ms): the episodes it
      // did not finish count as failures, the evaluation goes on.
      if (server->Poll() || *rc != 3)
        return Status::Internal("eval: wla3-g1sim run exited with " + std::to_string(*rc) + " on " +
                                c.task + "/" + c.setting + ": " + robot->Tail());
      ctx.reporter->Log("eval: " + c.task + "/" + c.setting + ": the robot got no usable chunk; " +
                        std::to_string(c.episodes - static_cast<int>(cell.size())) +
                        " episodes count as failures");
      for (int i = static_cast<int>(cell.size()); i < c.episodes; ++i)
        cell.push_back({c.task, c.setting, c.seed + static_cast<uint64_t>(i), false, 0,
                        "no_usable_chunk", c.fit});
    }
    progress->done += c.episodes;
    progress->successes += Successes(cell);
    run.episodes.insert(run.episodes.end(), cell.begin(), cell.end());
  }
  server->Terminate();
  for (int i = 0; i < 50 && !server->Poll(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  if (policy.kind != "expert") {
    run.chunks_rejected = ParseRejectedChunks(server->Output());
    if (run.chunks_rejected < 0)
      ctx.reporter->Log("eval: the policy service printed no stop line; refusals unknown");
  }
  return run;
}

json EpisodesJson(const std::vector<EvalEpisode>& episodes) {
  json rows = json::array();
  for (const EvalEpisode& e : episodes) {
    rows.push_back({{"task", e.task},
                    {"setting", e.setting},
                    {"seed", e.seed},
                    {"success", e.success},
                    {"steps", e.steps},
                    {"reason", e.reason},
                    {"fit", e.fit},
                    {"grasp_step", e.grasp_step},
                    {"reach_m", e.reach_m},
                    {"video", e.video},
                    {"takeovers", e.takeovers},
                    {"takeover_successes", e.takeover_successes}});
  }
  return rows;
}

std::vector<EvalEpisode> EpisodesFromJson(const json& episodes) {
  std::vector<EvalEpisode> out;
  if (!episodes.is_array()) return out;
  for (const json& e : episodes) {
    out.push_back({e.value("task", ""), e.value("setting", ""), e.value("seed", uint64_t{0}),
                   e.value("success", false), e.value("steps", 0), e.value("reason", ""),
                   e.value("fit", false), e.value("grasp_step", -1), e.value("reach_m", -1.0),
                   e.value("video", ""), e.value("takeovers", 0),
                   e.value("takeover_successes", 0)});
  }
  return out;
}

Status WriteAttemptFile(const StageContext& ctx, const std::string& path, json doc) {
  doc["attempt"] = ctx.attempt.attempt_id;
  return WriteFileAtomic(path, doc.dump(1));
}

Expected<json> WaitForAttemptFile(StageContext& ctx, const EvalOptions& o,
                                  const std::string& path) {
  const Deadline bound = Deadline::InMillis(o.gather_timeout_ms);
  for (;;) {
    if (std::filesystem::exists(path)) {
      WLA3_ASSIGN_OR_RETURN(std::string text, ReadFile(path));
      json j = json::parse(text, nullptr, false);
      if (!j.is_object()) return Status::Corruption("eval: " + path + " is not a JSON object");
      if (j.value("attempt", "") == ctx.attempt.attempt_id) return j;
    }
    if (bound.Expired())
      return Status::Timeout("eval: no " + path + " from attempt " + ctx.attempt.attempt_id +
                             " within gather_timeout_ms");
    if (!ctx.cancel->SleepFor(std::chrono::milliseconds(200)))
      return Status::Cancelled("eval: cancelled while waiting for " + path);
  }
}

}  // namespace wla3::stages
