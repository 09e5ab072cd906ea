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
#include "wla3/stages/eval_summary.h"  // the episodes and summaries it reports
#include "wla3/stages/stage.h"

namespace wla3::stages {

std::unique_ptr<Stage> MakeEvalStage();

}  // namespace wla3::stages
