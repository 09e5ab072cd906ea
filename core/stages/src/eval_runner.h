// How the eval stage runs episodes (private to core/stages): one policy service as a child
// process on a private DDS domain, `wla3-g1sim run` once per cell against it, and the
// ranks' episode files gathered by rank 0. The stage itself (eval_stage.cc) decides which
// cells run with which checkpoint and writes the report.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "eval_options.h"
#include "wla3/common/status.h"
#include "wla3/stages/eval_summary.h"
#include "wla3/stages/stage.h"

namespace wla3::stages {

// One `wla3-g1sim run`: `episodes` seeded episodes of a task in a setting, seeds
// seed .. seed + episodes - 1.
struct EvalCell {
  std::string task, setting;
  uint64_t seed = 0;
  int episodes = 0;
  bool fit = false;  // training seeds (the fit table), not unseen ones
};

// What serves the robot: "gpm" (checkpoint), "zero" or "expert" (the scripted oracle).
struct EvalPolicy {
  std::string kind;
  std::string checkpoint;  // policy "gpm" only
};

// Episodes done and to do over the whole stage, and the successes among those done, for
// its progress line (metrics "successes" and "success_rate": the stage's running totals,
// selection, evaluation and fit cells together, not the current cell's).
struct EvalProgress {
  int64_t done = 0, total = 0, successes = 0;
};

struct EvalRun {
  std::vector<EvalEpisode> episodes;
  int64_t chunks_rejected = -1;  // by the service's output checks; -1: not known
};

// Runs `cells` against one policy service started for them; logs go to
// <rank dir>/<tag>policy.log and <tag>run-<i>-<task>-<setting>.log (tag "" for the
// evaluation, "select-<candidate>-" for selection). Every wait is bounded
// by the options (start_timeout_ms, the episode timeout). A robot that got no
// usable chunk (exit 3) fails its remaining episodes and the run goes on.
// Errors: a child that cannot start or dies, a timeout, cancellation.
Expected<EvalRun> RunEvalCells(StageContext& ctx, const EvalOptions& options,
                               const EvalPolicy& policy, const std::vector<EvalCell>& cells,
                               const std::string& tag, EvalProgress* progress);

// The episodes as a JSON array (EvalEpisode fields) and back.
nlohmann::json EpisodesJson(const std::vector<EvalEpisode>& episodes);
std::vector<EvalEpisode> EpisodesFromJson(const nlohmann::json& episodes);

// Writes `doc` with "attempt" set to this attempt's id to `path`, atomically.
Status WriteAttemptFile(const StageContext& ctx, const std::string& path, nlohmann::json doc);
// Waits (bounded by options.gather_timeout_ms) until `path` holds a JSON object written by this
// attempt, and returns it; a file left by an earlier attempt is waited past.
// Errors: Timeout, Corruption (not a JSON object), Cancelled.
Expected<nlohmann::json> WaitForAttemptFile(StageContext& ctx, const EvalOptions& options,
                                            const std::string& path);

}  // namespace wla3::stages
