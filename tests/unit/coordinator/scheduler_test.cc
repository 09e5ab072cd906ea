#include "wla3/coordinator/scheduler.h"

#include <gtest/gtest.h>

#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "wla3/testing/gate_stage.h"
#include "wla3/testing/in_process_cluster.h"
#include "wla3/testing/support.h"

namespace wla3::coordinator {
namespace {

using nlohmann::json;
using testing::GateState;
using testing::InProcessCluster;

constexpr const char* kQuickDoctor =
    "version: 1\nname: quick\npipeline:\n  - stage: doctor\n    world_size: {min: 1, max: 2}\n"
    "    options: {rounds: 2, gemm_n: 32, gemm_repeats: 1, ping_count: 2,\n"
    "              payload_bytes: 1024, bandwidth_messages: 2}\n";

std::string GateSpec(int min, int max, int attempts = 3) {
  return "version: 1\nname: gate\npipeline:\n  - stage: doctor\n    world_size: {min: " +
         std::to_string(min) + ", max: " + std::to_string(max) +
         "}\n    max_attempts: " + std::to_string(attempts) + "\n";
}

json StatusBody(InProcessCluster& c, const std::string& job) {
  auto r = c.Call("status", job);
  EXPECT_TRUE(r.ok());
  return json::parse(r->body_json);
}

class SchedulerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    gate_ = std::make_shared<GateState>();
    testing::RegisterGateStage(gate_registry_, "doctor", gate_);
  }
  InProcessCluster::Options Opts(const stages::StageRegistry* reg) {
    InProcessCluster::Options o;
    o.db_path = dir_.File("jobs.db");
    o.artifact_dir = dir_.File("artifacts");
    o.registry = reg;
    o.adopt_grace_ms = 400;
    return o;
  }
  testing::TempDir dir_;
  std::shared_ptr<GateState> gate_;
  stages::StageRegistry gate_registry_;
};

TEST_F(SchedulerTest, DoctorJobRunsOnEveryFreeWorkerUpToMaxWorld) {
  InProcessCluster c(Opts(&stages::StageRegistry::Builtin()));
  ASSERT_TRUE(c.StartCoordinator().ok());
  for (auto w : {"w1", "w2", "w3"}) ASSERT_TRUE(c.AddWorker(w).ok());
  ASSERT_TRUE(c.WaitForIdleWorkers(3, Deadline::InMillis(5000)));
  auto job = c.Submit(kQuickDoctor);
  ASSERT_TRUE(job.ok()) << job.status().ToString();
  ASSERT_TRUE(c.WaitForJobState(*job, "succeeded", Deadline::InMillis(20000)));
  json body = StatusBody(c, *job);
  const json& ranks = body["result"]["stages"][0]["result"]["ranks"];
  ASSERT_EQ(ranks.size(), 2u);  // world max 2 of 3 workers
  EXPECT_EQ(ranks[0]["worker"], "w1");
  EXPECT_EQ(ranks[1]["worker"], "w2");
  EXPECT_GT(ranks[0]["gflops"].get<double>(), 0);
  EXPECT_GT(ranks[0]["rtt_us_p50"].get<double>(), 0);
  EXPECT_EQ(ranks[0]["rounds"], 2);
  EXPECT_EQ(body["attempts"].size(), 1u);
}

TEST_F(SchedulerTest, WaitsForMinimumWorldSize) {
  InProcessCluster c(Opts(&gate_registry_));
  ASSERT_TRUE(c.StartCoordinator().ok());
  ASSERT_TRUE(c.AddWorker("w1").ok());
  auto job = c.Submit(GateSpec(2, 2));
  ASSERT_TRUE(job.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  json body = StatusBody(c, *job);
  EXPECT_EQ(body["state"], "queued");
  EXPECT_NE(body["message"].get<std::string>().find("waiting for workers"), std::string::npos);
  EXPECT_EQ(gate_->started.load(), 0);
  ASSERT_TRUE(c.AddWorker("w2").ok());
  ASSERT_TRUE(c.WaitForJobState(*job, "running", Deadline::InMillis(5000)));
  gate_->Release();
  ASSERT_TRUE(c.WaitForJobState(*job, "succeeded", Deadline::InMillis(5000)));
  EXPECT_EQ(gate_->started.load(), 2);
}

TEST_F(SchedulerTest, LostWorkerIsRescheduledAndResumesFromCheckpoint) {
  InProcessCluster c(Opts(&gate_registry_));
  ASSERT_TRUE(c.StartCoordinator().ok());
  ASSERT_TRUE(c.AddWorker("w1").ok());
  auto job = c.Submit(GateSpec(1, 1));
  ASSERT_TRUE(job.ok());
  ASSERT_TRUE(c.WaitForJobState(*job, "running", Deadline::InMillis(5000)));
  // Wait for rank 0's checkpoint to reach the store.
  Deadline d = Deadline::InMillis(5000);
  while (StatusBody(c, *job)["stages"][0]["checkpoint"]["step"] != 3 && !d.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_TRUE(c.AddWorker("w2").ok());
  c.KillWorker("w1");
  d = Deadline::InMillis(5000);
  while (gate_->started.load() < 2 && !d.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  ASSERT_EQ(gate_->started.load(), 2);
  auto seen = gate_->Seen();
  EXPECT_EQ(seen[1].worker_id, "w2");
  EXPECT_EQ(seen[1].resume_step, 3);
  EXPECT_FALSE(seen[1].resume_path.empty());
  EXPECT_GT(seen[1].generation, seen[0].generation);
  gate_->Release();
  ASSERT_TRUE(c.WaitForJobState(*job, "succeeded", Deadline::InMillis(5000)));
  json body = StatusBody(c, *job);
  ASSERT_EQ(body["attempts"].size(), 2u);
  EXPECT_EQ(body["attempts"][0]["state"], "lost");
  EXPECT_NE(body["attempts"][0]["message"].get<std::string>().find("w1 lost"), std::string::npos);
  EXPECT_EQ(body["attempts"][1]["state"], "succeeded");
  EXPECT_EQ(body["stages"][0]["attempts_used"], 1);
  EXPECT_EQ(body["result"]["stages"][0]["result"]["ranks"][0]["resumed_from"], 3);
}

TEST_F(SchedulerTest, AStageWhoseRanksShareItsUnitsReportsTheSumOfTheirProgress) {
  // Under "annotate" every rank has its own episodes: 2 ranks at 3 of 10 each are 6 of
  // 20. Under "doctor" every rank runs the same rounds: rank 0's 3 of 10 is the stage's.
  for (const auto& [kind, step, total] :
       {std::tuple{"annotate", 6, 20}, std::tuple{"doctor", 3, 10}}) {
    stages::StageRegistry registry;
    auto gate = std::make_shared<GateState>();
    testing::RegisterGateStage(registry, kind, gate);
    InProcessCluster c(Opts(&registry));
    ASSERT_TRUE(c.StartCoordinator().ok());
    for (auto w : {"w1", "w2"}) ASSERT_TRUE(c.AddWorker(w).ok());
    auto job = c.Submit(std::string("version: 1\nname: share\npipeline:\n  - stage: ") + kind +
                        "\n    world_size: {min: 2, max: 2}\n");
    ASSERT_TRUE(job.ok()) << job.status().ToString();
    ASSERT_TRUE(c.WaitForJobState(*job, "running", Deadline::InMillis(5000)));
    Deadline d = Deadline::InMillis(5000);
    json stage;
    do {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      stage = StatusBody(c, *job)["stages"][0];
    } while ((stage["step"] != step || stage["total"] != total) && !d.Expired());
    EXPECT_EQ(stage["step"], step) << kind << ": " << stage.dump();
    EXPECT_EQ(stage["total"], total) << kind << ": " << stage.dump();
    // The job state that `wla3 watch` draws its bar from says the same (it used to say
    // rank 0's share, so the bar flipped between 3/10 and 6/20).
    auto seen = std::make_shared<std::pair<std::mutex, std::vector<jobs::JobStateMsg>>>();
    ASSERT_TRUE(c.client()
                    ->SubscribeJobStates([seen](const jobs::JobStateMsg& m) {
                      std::lock_guard<std::mutex> l(seen->first);
                      seen->second.push_back(m);
                    })
                    .ok());
    ASSERT_TRUE(c.Call("status", *job).ok());
    Deadline published = Deadline::InMillis(5000);
    bool got = false;
    while (!got && !published.Expired()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      std::lock_guard<std::mutex> l(seen->first);
      for (const auto& m : seen->second)
        got |= m.job_id == *job && m.step == step && m.total == total;
    }
    {
      std::lock_guard<std::mutex> l(seen->first);
      EXPECT_TRUE(got) << kind;
      for (const auto& m : seen->second) {
        if (m.job_id != *job || m.total == 0) continue;
        EXPECT_EQ(m.total, total) << kind << " " << m.step;
      }
    }
    gate->Release();
    ASSERT_TRUE(c.WaitForJobState(*job, "succeeded", Deadline::InMillis(5000)));
  }
}

// The next stage is scheduled on the final report of the last one, a moment before that
// stage's worker reports idle: it must wait for that worker rather than start on fewer.
TEST_F(SchedulerTest, TheNextStageWaitsForTheWorkerThatJustFinishedTheLastOne) {
  gate_->Release();  // every attempt finishes at once
  InProcessCluster c(Opts(&gate_registry_));
  ASSERT_TRUE(c.StartCoordinator().ok());
  ASSERT_TRUE(c.AddWorker("w1").ok());
  ASSERT_TRUE(c.AddWorker("w2").ok());
  ASSERT_TRUE(c.WaitForIdleWorkers(2, Deadline::InMillis(5000)));
  const std::string spec =
      "version: 1\nname: two\npipeline:\n"
      "  - stage: doctor\n    name: first\n    world_size: {min: 1, max: 1}\n"
      "  - stage: doctor\n    name: second\n    world_size: {min: 1, max: 2}\n"
      "  - stage: doctor\n    name: third\n    world_size: {min: 1, max: 2}\n";
  auto job = c.Submit(spec);
  ASSERT_TRUE(job.ok()) << job.status().ToString();
  ASSERT_TRUE(c.WaitForJobState(*job, "succeeded", Deadline::InMillis(10000)));
  std::vector<int> worlds(3, 0);
  for (const stages::StageAttempt& a : gate_->Seen())
    if (a.rank == 0) worlds[size_t(a.stage_index)] = a.world;
  EXPECT_EQ(worlds, (std::vector<int>{1, 2, 2}));
  EXPECT_EQ(gate_->started.load(), 5);
}

TEST_F(SchedulerTest, FailsTheJobWithTheReasonAfterMaxAttempts) {
  gate_->fail = true;
  InProcessCluster c(Opts(&gate_registry_));
  ASSERT_TRUE(c.StartCoordinator().ok());
  ASSERT_TRUE(c.AddWorker("w1").ok());
  auto job = c.Submit(GateSpec(1, 1, 2));
  ASSERT_TRUE(job.ok());
  ASSERT_TRUE(c.WaitForJobState(*job, "failed", Deadline::InMillis(5000)));
  json body = StatusBody(c, *job);
  std::string msg = body["message"];
  EXPECT_NE(msg.find("failed after 2 of 2 attempts"), std::string::npos) << msg;
  EXPECT_NE(msg.find("gate told to fail"), std::string::npos) << msg;
  EXPECT_EQ(gate_->started.load(), 2);
  EXPECT_EQ(body["attempts"].size(), 2u);
}

TEST_F(SchedulerTest, CancelStopsTheRunningAttemptAndFreesTheWorker) {
  InProcessCluster c(Opts(&gate_registry_));
  ASSERT_TRUE(c.StartCoordinator().ok());
  ASSERT_TRUE(c.AddWorker("w1").ok());
  auto job = c.Submit(GateSpec(1, 1));
  ASSERT_TRUE(job.ok());
  ASSERT_TRUE(c.WaitForJobState(*job, "running", Deadline::InMillis(5000)));
  auto r = c.Call("cancel", *job);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->code, "ok");
  EXPECT_EQ(c.JobState(*job), "cancelled");
  Deadline d = Deadline::InMillis(5000);
  while (gate_->cancelled.load() == 0 && !d.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(gate_->cancelled.load(), 1);
  // Cancelling again is refused; the freed worker takes the next job.
  EXPECT_EQ(c.Call("cancel", *job)->code, "failed_precondition");
  gate_->Release();
  auto next = c.Submit(GateSpec(1, 1));
  ASSERT_TRUE(next.ok());
  EXPECT_TRUE(c.WaitForJobState(*next, "succeeded", Deadline::InMillis(5000)));
}

TEST_F(SchedulerTest, RestartAdoptsAnAttemptItsWorkerStillRuns) {
  InProcessCluster c(Opts(&gate_registry_));
  ASSERT_TRUE(c.StartCoordinator().ok());
  ASSERT_TRUE(c.AddWorker("w1").ok());
  auto job = c.Submit(GateSpec(1, 1));
  ASSERT_TRUE(job.ok());
  ASSERT_TRUE(c.WaitForJobState(*job, "running", Deadline::InMillis(5000)));
  c.StopCoordinator();
  ASSERT_TRUE(c.StartCoordinator().ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // past adopt_grace_ms
  EXPECT_EQ(c.JobState(*job), "running");
  gate_->Release();
  ASSERT_TRUE(c.WaitForJobState(*job, "succeeded", Deadline::InMillis(5000)));
  json body = StatusBody(c, *job);
  EXPECT_EQ(body["attempts"].size(), 1u);  // adopted, not rerun
  EXPECT_EQ(gate_->started.load(), 1);
}

TEST_F(SchedulerTest, RestartReschedulesAnAttemptNobodyClaims) {
  InProcessCluster c(Opts(&gate_registry_));
  ASSERT_TRUE(c.StartCoordinator().ok());
  ASSERT_TRUE(c.AddWorker("w1").ok());
  auto job = c.Submit(GateSpec(1, 1));
  ASSERT_TRUE(job.ok());
  ASSERT_TRUE(c.WaitForJobState(*job, "running", Deadline::InMillis(5000)));
  c.StopCoordinator();
  c.KillWorker("w1");  // dies while the coordinator is down: nobody reports it lost
  ASSERT_TRUE(c.AddWorker("w2").ok());
  ASSERT_TRUE(c.StartCoordinator().ok());
  Deadline d = Deadline::InMillis(5000);
  while (gate_->started.load() < 2 && !d.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  gate_->Release();
  ASSERT_TRUE(c.WaitForJobState(*job, "succeeded", Deadline::InMillis(5000)));
  json body = StatusBody(c, *job);
  ASSERT_EQ(body["attempts"].size(), 2u);
  EXPECT_EQ(body["attempts"][0]["state"], "lost");
  EXPECT_NE(
      body["attempts"][0]["message"].get<std::string>().find("after the coordinator restarted"),
      std::string::npos);
  EXPECT_EQ(c.Call("list")->body_json.find("job-2"), std::string::npos);  // nothing duplicated
}

TEST_F(SchedulerTest, GarbageRequestsGetErrorRepliesAndTheCoordinatorStaysUp) {
  InProcessCluster c(Opts(&gate_registry_));
  ASSERT_TRUE(c.StartCoordinator().ok());
  EXPECT_EQ(c.Call("frobnicate")->code, "invalid_argument");
  EXPECT_EQ(c.Call("")->code, "invalid_argument");
  EXPECT_EQ(c.Call("status", "job-999")->code, "not_found");
  EXPECT_EQ(c.Call("cancel", "job-999")->code, "not_found");
  EXPECT_EQ(c.Call("logs", "no such job")->code, "not_found");
  EXPECT_EQ(c.Call("status", std::string(100000, 'x'))->code, "invalid_argument");
  EXPECT_EQ(c.Call("submit", "", std::string(2 << 20, 'y'))->code, "invalid_argument");
  auto bad = c.Call("submit", "", "version: 1\nname: x\npipeline:\n  - stage: nope\n");
  EXPECT_EQ(bad->code, "not_found");
  EXPECT_NE(bad->message.find("test.yaml:4:12"), std::string::npos) << bad->message;
  EXPECT_EQ(c.Call("submit", "", std::string("\x01\xff\xfe{{[[", 8))->code, "invalid_argument");
  EXPECT_EQ(c.Call("list", "", "", "{not json")->code, "ok");  // bad args: defaults
  jobs::ControlRequestMsg old;
  old.op = "list";
  old.version = 99;
  EXPECT_EQ(c.client()->Call(old, Deadline::InMillis(1000))->code, "failed_precondition");
  // Nothing was accepted, and the coordinator still answers.
  auto list = c.Call("list");
  ASSERT_TRUE(list.ok());
  EXPECT_EQ(list->code, "ok");
  EXPECT_EQ(json::parse(list->body_json)["jobs"].size(), 0u);
}

TEST_F(SchedulerTest, SubmitKeyMakesARetriedSubmitReturnTheSameJob) {
  InProcessCluster c(Opts(&gate_registry_));
  ASSERT_TRUE(c.StartCoordinator().ok());
  auto a = c.Call("submit", "", GateSpec(1, 1), "{\"submit_key\":\"k1\"}");
  auto b = c.Call("submit", "", GateSpec(1, 1), "{\"submit_key\":\"k1\"}");
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->body_json, b->body_json);
  EXPECT_EQ(json::parse(c.Call("list")->body_json)["jobs"].size(), 1u);
}

TEST_F(SchedulerTest, ASubmitBeyondTheUnfinishedJobLimitIsRefusedAndCreatesNothing) {
  InProcessCluster::Options o = Opts(&gate_registry_);
  o.max_unfinished_jobs = 2;
  InProcessCluster c(o);
  ASSERT_TRUE(c.StartCoordinator().ok());  // no worker: the jobs stay queued
  ASSERT_TRUE(c.Submit(GateSpec(1, 1)).ok());
  auto second = c.Submit(GateSpec(1, 1));
  ASSERT_TRUE(second.ok());
  auto third = c.Call("submit", "", GateSpec(1, 1));
  ASSERT_TRUE(third.ok());
  EXPECT_EQ(third->code, "failed_precondition");
  EXPECT_NE(third->message.find("--max-unfinished-jobs 2"), std::string::npos) << third->message;
  EXPECT_EQ(json::parse(c.Call("list")->body_json)["jobs"].size(), 2u);
  // A finished job no longer counts.
  ASSERT_EQ(c.Call("cancel", *second)->code, "ok");
  EXPECT_TRUE(c.Submit(GateSpec(1, 1)).ok());
}

TEST(RateMeter, AveragesBurstyReportsOverItsWindow) {
  // Two ranks each finish an episode every 2 s, 5 ms apart: 1 episode/s in all. From
  // consecutive reports the rate would swing between 0.5 and 200 per second.
  RateMeter m(10000);
  EXPECT_EQ(m.rate(), 0);
  int64_t step = 0;
  for (int64_t t = 0; t <= 30000; t += 2000) {
    m.Add(t, ++step);
    m.Add(t + 5, ++step);
  }
  EXPECT_NEAR(m.rate(), 1.0, 0.01);
  // Twice as fast from now on: within one window the rate is the new one.
  for (int64_t t = 32000; t <= 44000; t += 1000) {
    m.Add(t, ++step);
    m.Add(t + 5, ++step);
  }
  EXPECT_NEAR(m.rate(), 2.0, 0.01);
  // A resumed attempt goes back to its checkpoint: the window starts again.
  m.Add(45000, 3);
  EXPECT_EQ(m.rate(), 0);
  m.Add(46000, 5);
  EXPECT_NEAR(m.rate(), 2.0, 1e-9);
}

TEST(SchedulerOptions, ValidateNamesTheBrokenRule) {
  SchedulerOptions o;
  EXPECT_NE(o.Validate().message().find("artifact_dir"), std::string::npos);
  o.artifact_dir = "/tmp/x";
  EXPECT_TRUE(o.Validate().ok());
  o.tick_ms = 1;
  EXPECT_NE(o.Validate().message().find("tick_ms"), std::string::npos);
  o.tick_ms = 100;
  o.finishing_grace_ms = -1;
  EXPECT_NE(o.Validate().message().find("finishing_grace_ms"), std::string::npos);
}

}  // namespace
}  // namespace wla3::coordinator
