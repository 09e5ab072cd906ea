// The eval stage's episodes and what is read from them (eval_stage.h): the episode lines
// `wla3-g1sim run` prints, success per task, setting and macro, the Markdown table and
// bar chart of report.md and report.png, and the choice among checkpoint candidates.
// Pure functions of their arguments (the chart runs gnuplot), usable without a stage.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "wla3/common/status.h"

namespace wla3::stages {

struct EvalEpisode {
  std::string task, setting;
  uint64_t seed = 0;
  bool success = false;
  int steps = 0;
  std::string reason;
  bool fit = false;     // run on a training seed (fit_episodes), not an unseen one
  int grasp_step = -1;  // first step the object was held; -1 never (or not reported)
  // How near a hand came to the object's centre before the first grasp, in metres
  // (RobotEpisode::reach_error_m); -1 when not reported.
  double reach_m = -1;
  std::string video = {};  // its rollout video's file name in <artifact_dir>/videos; empty: none
  // Expert takeovers recorded in this episode (option takeover_steps), and how many of
  // them reached the goal.
  int takeovers = 0, takeover_successes = 0;
};

// Per-task, per-setting and macro success rates in [0, 1] from episodes of any ranks.
struct EvalSummary {
  std::vector<std::string> tasks, settings;    // in first-seen order
  std::vector<std::vector<double>> cell_rate;  // [task][setting], -1 if none
  std::vector<double> task_rate, setting_rate;
  double macro = 0;  // mean of the task rates (each task weighs the same)
  int episodes = 0, successes = 0;
  // Episodes in which a hand held the object at some step, and failures among them:
  // failures - failed_after_grasp never got hold of the object.
  int grasped = 0, failed_after_grasp = 0;
  // Median reach_m of the failures that never held the object (-1: none reported): a
  // few centimetres is an imprecise reach, ten a policy that did not find the object.
  double never_held_median_reach_m = -1;
};
EvalSummary SummariseEval(const std::vector<EvalEpisode>& episodes);
std::string EvalMarkdown(const EvalSummary& s);
// A PNG bar chart drawn by gnuplot: success (%) per task and for the macro-average, a
// labelled bar per setting, with the data (.dat) and script (.gp) beside `path`.
// Errors: Unavailable without gnuplot on PATH, IoError, Internal when gnuplot fails
// (bounded to 60 s).
Status WriteEvalChart(const EvalSummary& s, const std::string& path);
// Parses one "episode robot .. task T setting S seed K success B steps N reason R
// [grasp_step G] [reach_m D] [video FILE] [takeovers N takeover_successes M]" line printed by
// wla3-g1sim run. False when the line is not one.
bool ParseEpisodeLine(const std::string& line, EvalEpisode* e);
// The chunks a policy service refused (its output checks), from the "wla3-policy
// stopped: ... rejected N ..." line it prints on exit; -1 without that line.
int64_t ParseRejectedChunks(const std::string& output);

// The index of the highest validation rate, the later one on a tie (more training for
// the same result). REQUIRES: !macro.empty().
size_t BestCandidate(const std::vector<double>& macro);

// A rate in [0, 1] as a percentage with one decimal; "–" below 0 (no episode).
std::string Pct(double r);

}  // namespace wla3::stages
