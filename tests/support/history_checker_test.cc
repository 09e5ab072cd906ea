// The history checker finds each broken guarantee in a deliberately broken history, and
// nothing in a real one (a job run by an in-process cluster on a real SQLite store).
#include "wla3/testing/history_checker.h"

#include <gtest/gtest.h>

#include "wla3/testing/gate_stage.h"
#include "wla3/testing/in_process_cluster.h"
#include "wla3/testing/support.h"

namespace wla3::testing {
namespace {

using coordinator::AttemptRecord;
using coordinator::RankRecord;

std::string Lines(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& line : v) out += "\n  " + line;
  return out;
}
bool Has(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

AttemptRecord Attempt(const std::string& job, int number, const std::string& state, int64_t start,
                      int64_t end, std::vector<std::string> hashes) {
  AttemptRecord a;
  a.id = job + ".s0.a" + std::to_string(number);
  a.job_id = job;
  a.number = number;
  a.generation = uint32_t(number);
  a.state = state;
  a.started_ms = start;
  a.ended_ms = end;
  for (size_t r = 0; r < hashes.size(); ++r) {
    RankRecord rk;
    rk.attempt_id = a.id;
    rk.rank = int(r);
    rk.worker_id = "w" + std::to_string(r + 1);
    rk.state = state;
    rk.result_json = "{\"param_hash\": \"" + hashes[r] + "\"}";
    a.ranks.push_back(rk);
  }
  return a;
}

// job-1: one stage, a lost attempt then a succeeded one on two replicas that agree.
History Good() {
  JobHistory j;
  j.job.seq = 1;
  j.job.id = "job-1";
  j.job.state = "succeeded";
  j.job.created_ms = 1000;
  j.job.ended_ms = 5000;
  coordinator::StageRecord s;
  s.job_id = "job-1";
  s.index = 0;
  s.name = "train";
  s.state = "succeeded";
  j.stages.push_back(s);
  j.attempts.push_back(Attempt("job-1", 1, "lost", 1100, 2000, {"aa", "aa"}));
  j.attempts.push_back(Attempt("job-1", 2, "succeeded", 2100, 4900, {"bb", "bb"}));
  History h;
  h.jobs.push_back(j);
  return h;
}

HistoryRules Rules() { return {.accepted_jobs = {"job-1"}, .job_bound_ms = 10000}; }

TEST(HistoryChecker, AGoodHistoryPasses) {
  auto v = CheckHistory(Good(), Rules());
  EXPECT_TRUE(v.empty()) << Lines(v);
}

TEST(HistoryChecker, FindsEveryBrokenGuarantee) {
  History h = Good();
  HistoryRules rules = Rules();
  rules.accepted_jobs.insert("job-7");  // acknowledged, then lost
  auto v = CheckHistory(h, rules);
  ASSERT_EQ(1u, v.size()) << Lines(v);
  EXPECT_TRUE(Has(v[0], "job-7 was accepted but is not in the store")) << v[0];

  h = Good();
  h.jobs[0].job.state = "running";
  h.jobs[0].job.ended_ms = 0;
  v = CheckHistory(h, Rules());
  ASSERT_FALSE(v.empty()) << "nothing found";
  EXPECT_TRUE(Has(v[0], "job-1 has not ended: running")) << v[0];

  h = Good();
  h.jobs[0].job.ended_ms = 20000;  // over its 10 s bound
  v = CheckHistory(h, Rules());
  ASSERT_EQ(1u, v.size()) << Lines(v);
  EXPECT_TRUE(Has(v[0], "more than its bound")) << v[0];

  h = Good();
  h.jobs[0].attempts[0].state = "succeeded";  // the stage committed twice
  v = CheckHistory(h, Rules());
  ASSERT_EQ(1u, v.size()) << Lines(v);
  EXPECT_TRUE(Has(v[0], "stage 0 (train) committed 2 times")) << v[0];

  h = Good();
  h.jobs[0].attempts[1].state = "failed";  // a succeeded stage with no succeeded attempt
  v = CheckHistory(h, Rules());
  ASSERT_FALSE(v.empty()) << "nothing found";
  EXPECT_TRUE(Has(v[0], "succeeded without a succeeded attempt")) << v[0];

  h = Good();
  h.jobs[0].attempts[1].generation = 1;  // reused generation
  v = CheckHistory(h, Rules());
  ASSERT_EQ(1u, v.size()) << Lines(v);
  EXPECT_TRUE(Has(v[0], "share generation 1")) << v[0];

  h = Good();
  h.jobs[0].attempts[0].ended_ms = 0;  // the first attempt never ended: two live at once
  v = CheckHistory(h, Rules());
  ASSERT_EQ(1u, v.size()) << Lines(v);
  EXPECT_TRUE(Has(v[0], "while job-1.s0.a1 was live")) << v[0];

  h = Good();
  h.jobs[0].attempts[1].ranks[1].result_json = "{\"param_hash\": \"bc\"}";  // diverged replica
  v = CheckHistory(h, Rules());
  ASSERT_EQ(1u, v.size()) << Lines(v);
  EXPECT_TRUE(Has(v[0], "rank 1 ended with param_hash bc, rank 0 with bb")) << v[0];
}

TEST(HistoryChecker, AJobRunThroughARealStorePasses) {
  TempDir dir;
  auto gate = std::make_shared<GateState>();
  gate->Release();
  stages::StageRegistry registry;
  RegisterGateStage(registry, "doctor", gate);
  std::set<std::string> accepted;
  {
    InProcessCluster c({.db_path = dir.File("jobs.db"),
                        .artifact_dir = dir.File("artifacts"),
                        .registry = &registry});
    ASSERT_TRUE(c.StartCoordinator().ok());
    ASSERT_TRUE(c.AddWorker("w1").ok());
    ASSERT_TRUE(c.AddWorker("w2").ok());
    for (int i = 0; i < 2; ++i) {
      auto job = c.Submit(
          "version: 1\nname: gate\npipeline:\n  - stage: doctor\n    world_size: {min: 1, "
          "max: 2}\n");
      ASSERT_TRUE(job.ok()) << job.status().ToString();
      accepted.insert(*job);
    }
    for (const auto& id : accepted)
      ASSERT_TRUE(c.WaitForJobState(id, "succeeded", Deadline::InMillis(10000)));
  }
  auto history = ReadHistory(dir.File("jobs.db"));
  ASSERT_TRUE(history.ok()) << history.status().ToString();
  ASSERT_EQ(2u, history->jobs.size());
  auto v = CheckHistory(*history, {.accepted_jobs = accepted, .job_bound_ms = 10000});
  EXPECT_TRUE(v.empty()) << Lines(v);
  EXPECT_EQ(1u, CheckHistory(*history, {.accepted_jobs = {"job-3"}}).size());
}

}  // namespace
}  // namespace wla3::testing
