// The `eval` stage: closed-loop evaluation of a policy in the G1 simulator over DDS
// (paper Figure 6; DESIGN.md §6, §8, §9).
//
// The cells (task × setting) are shared round-robin among the ranks: cell i belongs to
// rank i % world. Each rank takes a private DDS domain (a claim of wla3/common/
// domain_lock.h, the registry tests use, so two ranks or jobs on a host never share one),
// starts a policy service for its share as a child process (`wla3-policy --checkpoint`,
// or `--policy zero`, or the scripted expert `wla3-g1sim expert-serve` as an oracle),
// and runs `wla3-g1sim run` once per cell: `episodes` seeded episodes (seeds seed ..
// seed + episodes - 1). Every child has a bounded wait and is killed and reaped on
// timeout, cancellation or error. Each rank writes rank-<r>/episodes.json (tagged with the attempt
// id); rank 0 waits (bounded) for every rank's file and aggregates success per task, per setting
// and the macro-average over tasks, and writes the report artifact:
//   <artifact_dir>/report.json   every episode, per-cell, per-task, per-setting, macro
//   <artifact_dir>/report.md     the Markdown table (rows: tasks, columns: settings)
//   <artifact_dir>/report.png    a bar chart: success per task and the macro-average,
//                                one bar per setting (colours in report.md)
//   <artifact_dir>/videos/       rollout videos (option videos: the first N unseen-seed
//                                episodes of each cell; H.264 MP4 that browsers play),
//                                listed in report.json "videos" and linked from report.md
// With fit_episodes > 0 each task also runs that many standard-setting episodes on the
// training seeds fit_seed.. ("fit" cells, shared round-robin after the others); report.json
// holds them under "fit" and report.md as a second table, so that fit (training seeds)
// and generalisation (unseen seeds) are read side by side; the rates above count only
// the unseen seeds.
// With takeover_steps set (DAgger data), the fit cells' robots record expert takeovers
// (wla3-g1sim run --takeover): at each listed control step the episode reaches, the
// scripted expert finishes a copy of the episode from the state the policy reached, and
// the recording goes to <artifact_dir>/takeover/, a data folder a later gpm_post trains
// on beside the demonstrations; report.json counts them under "takeover". Only training
// seeds are taken over, so the unseen and validation seeds stay unseen. Needs lockstep.
// With select_from set (policy gpm), the stage first selects the checkpoint it evaluates:
// each candidate (every select_from/step-<N>/<checkpoint's file name>, in step order,
// then `checkpoint` itself) runs select_episodes standard-setting episodes per task on
// the validation seeds select_seed.. (cells shared round-robin, one policy service per
// candidate and rank); rank 0 picks BestCandidate of their macro rates and writes
// <artifact_dir>/select.json, which the other ranks wait for; report.json then names the
// selected checkpoint and holds the table under "selection". Validation seeds that
// overlap the evaluation or fit seeds are refused.
// Rank 0's result row holds the per-task, per-setting and macro rates (%), which
// `wla3 watch` prints as the stage's result table; the table is also logged.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/stages/stage.h"

namespace wla3::stages {

struct EvalEpisode {
  std::string task, setting;
  uint64_t seed = 0;
  bool success = false;
  int steps = 0;
  std::string reason;
  bool fit = false;  // run on a training seed (fit_episodes), not an unseen one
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

std::unique_ptr<Stage> MakeEvalStage();

}  // namespace wla3::stages
