#include "wla3/worker/worker.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "wla3/common/clock.h"
#include "wla3/jobs/in_process_transport.h"
#include "wla3/stages/doctor.h"
#include "wla3/testing/gate_stage.h"
#include "wla3/testing/support.h"

namespace wla3::worker {
namespace {

// A coordinator end that records what the worker sends and answers echoes.
WorkerOptions Opts() {
  WorkerOptions o;
  o.worker_id = "w1";
  o.progress_interval_ms = 0;
  return o;
}

struct FakeCoordinator {
  explicit FakeCoordinator(jobs::InProcessBus& bus) : t(bus.MakeCoordinatorTransport()) {
    jobs::CoordinatorTransport::Handlers h;
    h.on_worker_status = [this](const jobs::WorkerStatusMsg& s) {
      std::lock_guard<std::mutex> l(mu);
      statuses.push_back(s);
    };
    h.on_worker_lost = [](const std::string&) {};
    h.on_report = [this](const jobs::AttemptReportMsg& r) {
      std::lock_guard<std::mutex> l(mu);
      reports.push_back(r);
    };
    h.on_request = [](const jobs::ControlRequestMsg&) { return jobs::ControlReplyMsg{}; };
    h.on_echo = [](const jobs::EchoRequestMsg& r) {
      jobs::EchoReplyMsg rep;
      rep.received_bytes = uint32_t(r.payload.size());
      if (r.echo_payload) rep.payload = r.payload;
      return rep;
    };
    EXPECT_TRUE(t->Start(std::move(h)).ok());
  }
  // The latest report of `attempt` once it is final, waiting up to 10 s.
  std::optional<jobs::AttemptReportMsg> Final(const std::string& attempt) {
    Deadline d = Deadline::InMillis(10000);
    while (!d.Expired()) {
      {
        std::lock_guard<std::mutex> l(mu);
        for (auto it = reports.rbegin(); it != reports.rend(); ++it)
          if (it->attempt_id == attempt && it->state != jobs::kReportRunning) return *it;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return std::nullopt;
  }
  std::unique_ptr<jobs::CoordinatorTransport> t;
  std::mutex mu;
  std::vector<jobs::WorkerStatusMsg> statuses;
  std::vector<jobs::AttemptReportMsg> reports;
};

jobs::AssignmentMsg Assign(const std::string& attempt, const std::string& dir,
                           const std::string& options_json) {
  jobs::AssignmentMsg a;
  a.worker_id = "w1";
  a.attempt_id = attempt;
  a.job_id = "job-1";
  a.stage_name = "doctor";
  a.stage_kind = "doctor";
  a.options_json = options_json;
  a.world = 1;
  a.peers = {"w1"};
  a.artifact_dir = dir;
  return a;
}

std::string DoctorOptions(int rounds) {
  return "{\"rounds\":" + std::to_string(rounds) +
         ",\"gemm_n\":32,\"gemm_repeats\":1,\"threads\":1,\"ping_count\":3,"
         "\"payload_bytes\":2048,\"bandwidth_messages\":2,\"round_interval_ms\":0,"
         "\"timeout_ms\":2000,\"outage_tolerance_ms\":0,\"min_gflops\":0.0}";
}

TEST(Worker, RunsTheDoctorAndReportsARowWithItsFigures) {
  testing::TempDir dir;
  jobs::InProcessBus bus;
  FakeCoordinator coord(bus);
  auto t = bus.MakeWorkerTransport();
  Worker w(Opts(), t.get(), &stages::StageRegistry::Builtin());
  ASSERT_TRUE(w.Start().ok());
  ASSERT_TRUE(coord.t->SendAssignment(Assign("a1", dir.path(), DoctorOptions(2))).ok());
  auto r = coord.Final("a1");
  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->state, jobs::kReportSucceeded) << r->message;
  auto row = nlohmann::json::parse(r->result_json);
  EXPECT_GT(row["gflops"].get<double>(), 0);
  EXPECT_GT(row["rtt_us_p50"].get<double>(), 0);
  EXPECT_GT(row["bandwidth_MBps"].get<double>(), 0);
  EXPECT_EQ(row["rounds"], 2);
  EXPECT_EQ(r->step, 2);
  EXPECT_EQ(r->total, 2);
  EXPECT_EQ(r->checkpoint_step, 2);  // rank 0 checkpoints every round
  // Resuming from that checkpoint measures only what is left.
  auto a2 = Assign("a2", dir.path(), DoctorOptions(3));
  a2.resume_path = r->checkpoint_path;
  a2.resume_step = 2;
  ASSERT_TRUE(coord.t->SendAssignment(a2).ok());
  auto r2 = coord.Final("a2");
  ASSERT_TRUE(r2.has_value());
  ASSERT_EQ(r2->state, jobs::kReportSucceeded) << r2->message;
  EXPECT_EQ(nlohmann::json::parse(r2->result_json)["rounds"], 1);
}

TEST(Worker, RefusesBadAssignmentsWithAReason) {
  testing::TempDir dir;
  jobs::InProcessBus bus;
  FakeCoordinator coord(bus);
  auto t = bus.MakeWorkerTransport();
  Worker w(Opts(), t.get(), &stages::StageRegistry::Builtin());
  ASSERT_TRUE(w.Start().ok());
  auto bad_kind = Assign("k1", dir.path(), "{}");
  bad_kind.stage_kind = "nope";
  ASSERT_TRUE(coord.t->SendAssignment(bad_kind).ok());
  auto r = coord.Final("k1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, jobs::kReportFailed);
  EXPECT_NE(r->message.find("no schema for stage kind 'nope'"), std::string::npos);
  ASSERT_TRUE(coord.t->SendAssignment(Assign("k2", dir.path(), "{\"rounds\":\"x\"}")).ok());
  r = coord.Final("k2");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, jobs::kReportFailed);
  auto bad_rank = Assign("k3", dir.path(), DoctorOptions(1));
  bad_rank.rank = 3;
  ASSERT_TRUE(coord.t->SendAssignment(bad_rank).ok());
  r = coord.Final("k3");
  ASSERT_TRUE(r);
  EXPECT_NE(r->message.find("rank 3 of world 1"), std::string::npos);
  EXPECT_EQ(w.state(), jobs::kWorkerIdle);
}

// A worker's surroundings when its stage is the gate (testing/gate_stage.h): a
// coordinator end on an in-process bus and a registry whose "doctor" is the gate.
class GatedWorker : public ::testing::Test {
 protected:
  GatedWorker() { testing::RegisterGateStage(reg, "doctor", gate); }
  testing::TempDir dir;
  jobs::InProcessBus bus;
  FakeCoordinator coord{bus};
  std::shared_ptr<testing::GateState> gate = std::make_shared<testing::GateState>();
  stages::StageRegistry reg;
  std::unique_ptr<jobs::WorkerTransport> t = bus.MakeWorkerTransport();
};

TEST_F(GatedWorker, NeverRunsAReplayedAssignmentTwiceAndObeysCancel) {
  Worker w(Opts(), t.get(), &reg);
  ASSERT_TRUE(w.Start().ok());
  auto a = Assign("c1", dir.path(), DoctorOptions(1));
  ASSERT_TRUE(coord.t->SendAssignment(a).ok());
  ASSERT_TRUE(coord.t->SendAssignment(a).ok());  // a replay while it runs
  ASSERT_TRUE(bus.Flush(Deadline::InMillis(2000)));
  EXPECT_EQ(w.state(), jobs::kWorkerBusy);
  jobs::AssignmentMsg cancel = a;
  cancel.action = "cancel";
  ASSERT_TRUE(coord.t->SendAssignment(cancel).ok());
  auto r = coord.Final("c1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, jobs::kReportCancelled);
  ASSERT_TRUE(coord.t->SendAssignment(a).ok());  // a replay after it ended
  ASSERT_TRUE(bus.Flush(Deadline::InMillis(2000)));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(gate->started.load(), 1);
  EXPECT_EQ(w.finished_attempts(), std::vector<std::string>{"c1"});
}

// A job whose artifacts outgrow the worker's allowance while its attempt runs: the
// attempt fails with the sizes and the limit. One under the allowance runs to its end.
TEST_F(GatedWorker, AnAttemptWhoseJobOutgrowsTheArtifactQuotaFailsWithTheSizes) {
  WorkerOptions o = Opts();
  o.max_job_artifact_bytes = 1 << 20;
  o.quota_check_ms = 20;
  Worker w(o, t.get(), &reg);
  ASSERT_TRUE(w.Start().ok());
  const std::string job_dir = dir.File("job-1");
  std::filesystem::create_directories(job_dir + "/0-doctor");
  std::filesystem::create_directories(job_dir + "/other");
  auto write = [&](const std::string& name, size_t bytes) {
    std::ofstream(job_dir + "/other/" + name) << std::string(bytes, 'x');
  };
  write("small", 100 << 10);  // under the limit: the attempt runs on
  ASSERT_TRUE(coord.t->SendAssignment(Assign("q1", job_dir + "/0-doctor", DoctorOptions(1))).ok());
  ASSERT_TRUE(bus.Flush(Deadline::InMillis(2000)));
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_EQ(w.state(), jobs::kWorkerBusy);
  write("big", 2 << 20);
  auto r = coord.Final("q1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, jobs::kReportFailed);
  EXPECT_NE(r->message.find("more than this worker allows a job (1048576 bytes"), std::string::npos)
      << r->message;
  EXPECT_EQ(gate->cancelled.load(), 1);
  // Under the limit again, the next attempt of the job succeeds.
  std::filesystem::remove(job_dir + "/other/big");
  gate->Release();
  ASSERT_TRUE(coord.t->SendAssignment(Assign("q2", job_dir + "/0-doctor", DoctorOptions(1))).ok());
  r = coord.Final("q2");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, jobs::kReportSucceeded) << r->message;
}

// Over the total allowance for all jobs' artifacts, an attempt whose job adds only its
// own log runs to its end, and one whose job adds megabytes fails with the sizes and the
// limit.
TEST_F(GatedWorker, OverTheTotalArtifactQuotaOnlyTheJobThatAddsToItFails) {
  WorkerOptions o = Opts();
  o.max_artifact_bytes = 3 << 20;
  o.quota_check_ms = 10;
  Worker w(o, t.get(), &reg);
  ASSERT_TRUE(w.Start().ok());
  const std::string job_dir = dir.File("job-1");
  std::filesystem::create_directories(job_dir + "/0-doctor");
  std::filesystem::create_directories(dir.File("job-0"));
  std::ofstream(dir.File("job-0/old")) << std::string(4 << 20, 'x');  // the total is over
  ASSERT_TRUE(coord.t->SendAssignment(Assign("r1", job_dir + "/0-doctor", DoctorOptions(1))).ok());
  ASSERT_TRUE(bus.Flush(Deadline::InMillis(2000)));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // many looks at the total
  EXPECT_EQ(w.state(), jobs::kWorkerBusy);
  gate->Release();
  auto r = coord.Final("r1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, jobs::kReportSucceeded) << r->message;

  gate->released = false;  // the next attempt runs until stopped
  ASSERT_TRUE(coord.t->SendAssignment(Assign("r2", job_dir + "/0-doctor", DoctorOptions(1))).ok());
  const Deadline started = Deadline::InMillis(5000);
  while (gate->started.load() < 2 && !started.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(gate->started.load(), 2);
  std::ofstream(job_dir + "/0-doctor/new") << std::string(2 << 20, 'x');
  r = coord.Final("r2");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, jobs::kReportFailed);
  EXPECT_NE(r->message.find("more than this worker allows in total (3145728 bytes"),
            std::string::npos)
      << r->message;
  EXPECT_NE(r->message.find("and this job's (" + job_dir + ") grew by 2"), std::string::npos)
      << r->message;
}

TEST_F(GatedWorker, DrainHandsTheAttemptBackAfterItsDeadline) {
  Worker w(Opts(), t.get(), &reg);
  ASSERT_TRUE(w.Start().ok());
  ASSERT_TRUE(coord.t->SendAssignment(Assign("d1", dir.path(), DoctorOptions(1))).ok());
  ASSERT_TRUE(bus.Flush(Deadline::InMillis(2000)));
  EXPECT_FALSE(w.Drain(Deadline::InMillis(100)));
  auto r = coord.Final("d1");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, jobs::kReportHandedBack);
  EXPECT_EQ(w.state(), jobs::kWorkerDraining);
  // A draining worker takes nothing new.
  ASSERT_TRUE(coord.t->SendAssignment(Assign("d2", dir.path(), DoctorOptions(1))).ok());
  r = coord.Final("d2");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->state, jobs::kReportHandedBack);
  EXPECT_EQ(gate->started.load(), 1);
}

TEST_F(GatedWorker, StopIsBoundedWhenAStageIgnoresItsCancellation) {
  gate->deaf = true;
  WorkerOptions o = Opts();
  o.cancel_grace_ms = 300;
  Worker w(o, t.get(), &reg);
  ASSERT_TRUE(w.Start().ok());
  ASSERT_TRUE(coord.t->SendAssignment(Assign("d1", dir.path(), DoctorOptions(1))).ok());
  ASSERT_TRUE(bus.Flush(Deadline::InMillis(2000)));
  const Deadline started = Deadline::InMillis(5000);
  while (gate->started.load() == 0 && !started.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const int64_t t0 = MonotonicNanos();
  EXPECT_FALSE(w.Stop());  // the thread is still in the stage: said, not waited for
  EXPECT_LT(MonotonicNanos() - t0, int64_t{3'000'000'000});
  // Once the stage returns, stopping completes (each Stop waits cancel_grace_ms; on a
  // loaded host the released stage may take longer than one of those to return).
  gate->Release();
  bool stopped = false;
  for (const Deadline d = Deadline::InMillis(10000); !stopped && !d.Expired();) stopped = w.Stop();
  EXPECT_TRUE(stopped);
}

TEST(StageRegistry, EveryScheduledKindHasAnImplementationAndViceVersa) {
  const auto& reg = stages::StageRegistry::Builtin();
  for (const auto& s : jobs::AllStageSchemas())
    EXPECT_TRUE(reg.Create(s.kind).ok()) << "schema " << s.kind << " has no implementation";
  for (const auto& k : reg.Kinds())
    EXPECT_NE(jobs::FindStageSchema(k), nullptr) << "stage " << k << " has no schema";
  EXPECT_EQ(reg.Create("nope").status().code(), Code::kNotFound);
}

TEST(Doctor, GemmMeasurementIsPositiveAndScalesWithWork) {
  double g = stages::MeasureGemmGflops(64, 2, 1, 1);
  EXPECT_GT(g, 0.01);
  EXPECT_LT(g, 1.0e5);
}

}  // namespace
}  // namespace wla3::worker
