// The history checker of the fault tests: reads back what the coordinator's store
// recorded (jobs, stages, attempts with their ranks, events) and checks the guarantees
// wla3 makes whatever was killed, cut or filled meanwhile. Each broken guarantee is one
// line naming the job, stage or attempt and what was wrong; an empty list passes.
//
//   auto history = ReadHistory(store);                 // or ReadHistory("jobs.db")
//   HistoryRules rules{.accepted_jobs = {"job-1", "job-2"}, .job_bound_ms = 120000};
//   EXPECT_THAT(CheckHistory(*history, rules), ::testing::IsEmpty());
//
// The guarantees:
//   lost        every job a client was told was accepted is in the store;
//   terminal    every job has ended (succeeded, failed or cancelled), within
//               job_bound_ms of its submission when that is set;
//   committed   no stage has more than one succeeded attempt, a succeeded job has every
//               stage succeeded, and a succeeded stage has a succeeded attempt;
//   generation  no two attempts of a stage share a membership generation, and no two
//               attempts of a stage were live at once (their [start, end] intervals do
//               not overlap; one without an end is live until now);
//   replicas    the ranks of a succeeded attempt report the same param_hash (when the
//               stage reports one: the training stages do). The store keeps only each
//               rank's final result, so this is checked at the stage's last commit; the
//               training loop compares hashes every hash_every steps itself.
#pragma once

#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "wla3/common/status.h"
#include "wla3/coordinator/job_store.h"

namespace wla3::testing {

struct JobHistory {
  coordinator::JobRecord job;
  std::vector<coordinator::StageRecord> stages;
  std::vector<coordinator::AttemptRecord> attempts;
  std::vector<coordinator::EventRecord> events;
};

struct History {
  std::vector<JobHistory> jobs;  // in submission order
};

struct HistoryRules {
  std::set<std::string> accepted_jobs;  // ids the clients got back from submit
  bool require_terminal = true;
  int64_t job_bound_ms = 0;  // 0: no bound on a job's duration
};

Expected<History> ReadHistory(coordinator::JobStore& store);
// Opens the file itself; the coordinator writing it may be running (WAL readers do not
// block it) or stopped.
Expected<History> ReadHistory(const std::string& db_path);

std::vector<std::string> CheckHistory(const History& history, const HistoryRules& rules);

}  // namespace wla3::testing
