#include "wla3/jobs/in_process_transport.h"

#include <gtest/gtest.h>

#include <atomic>
#include <mutex>
#include <vector>

namespace wla3::jobs {
namespace {

CoordinatorTransport::Handlers Recording(std::vector<std::string>* log, std::mutex* mu) {
  CoordinatorTransport::Handlers h;
  h.on_worker_status = [=](const WorkerStatusMsg& s) {
    std::lock_guard<std::mutex> l(*mu);
    log->push_back("status " + s.worker_id + " " + s.state);
  };
  h.on_worker_lost = [=](const std::string& w) {
    std::lock_guard<std::mutex> l(*mu);
    log->push_back("lost " + w);
  };
  h.on_report = [=](const AttemptReportMsg& r) {
    std::lock_guard<std::mutex> l(*mu);
    log->push_back("report " + r.attempt_id + " " + r.state);
  };
  h.on_request = [](const ControlRequestMsg& r) {
    ControlReplyMsg rep;
    rep.body_json = "echo:" + r.op;
    return rep;
  };
  h.on_echo = [](const EchoRequestMsg& r) {
    EchoReplyMsg rep;
    rep.received_bytes = uint32_t(r.payload.size());
    return rep;
  };
  return h;
}

TEST(InProcessBus, LateCoordinatorReceivesCurrentStatusAndReports) {
  InProcessBus bus;
  auto w = bus.MakeWorkerTransport();
  ASSERT_TRUE(w->Start("w1", {[](const AssignmentMsg&) {}}).ok());
  WorkerStatusMsg s;
  s.worker_id = "w1";
  s.state = kWorkerBusy;
  ASSERT_TRUE(w->PublishStatus(s).ok());
  AttemptReportMsg r;
  r.attempt_id = "a1";
  r.worker_id = "w1";
  ASSERT_TRUE(w->PublishReport(r).ok());
  r.state = kReportSucceeded;
  ASSERT_TRUE(w->PublishReport(r).ok());  // replaces the first: latest per key

  std::vector<std::string> log;
  std::mutex mu;
  auto c = bus.MakeCoordinatorTransport();
  ASSERT_TRUE(c->Start(Recording(&log, &mu)).ok());
  ASSERT_TRUE(bus.Flush(Deadline::InMillis(2000)));
  std::lock_guard<std::mutex> l(mu);
  EXPECT_NE(std::find(log.begin(), log.end(), "status w1 busy"), log.end());
  EXPECT_NE(std::find(log.begin(), log.end(), "report a1 succeeded"), log.end());
}

TEST(InProcessBus, AssignmentsReachOnlyTheirWorkerAndKillIsReported) {
  InProcessBus bus;
  std::vector<std::string> log;
  std::mutex mu;
  auto c = bus.MakeCoordinatorTransport();
  ASSERT_TRUE(c->Start(Recording(&log, &mu)).ok());
  std::atomic<int> w1_got{0}, w2_got{0};
  auto w1 = bus.MakeWorkerTransport();
  auto w2 = bus.MakeWorkerTransport();
  ASSERT_TRUE(w1->Start("w1", {[&](const AssignmentMsg&) { ++w1_got; }}).ok());
  ASSERT_TRUE(w2->Start("w2", {[&](const AssignmentMsg&) { ++w2_got; }}).ok());
  AssignmentMsg a;
  a.worker_id = "w2";
  ASSERT_TRUE(c->SendAssignment(a).ok());
  ASSERT_TRUE(bus.Flush(Deadline::InMillis(2000)));
  EXPECT_EQ(w1_got.load(), 0);
  EXPECT_EQ(w2_got.load(), 1);
  bus.KillWorker("w2");
  ASSERT_TRUE(bus.Flush(Deadline::InMillis(2000)));
  EXPECT_FALSE(w2->PublishStatus(WorkerStatusMsg{}).ok());
  std::lock_guard<std::mutex> l(mu);
  EXPECT_EQ(log.back(), "lost w2");
}

TEST(InProcessBus, CallsWithoutCoordinatorAreUnavailable) {
  InProcessBus bus;
  auto client = bus.MakeClientTransport();
  auto r = client->Call(ControlRequestMsg{}, Deadline::InMillis(100));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), Code::kUnavailable);
  std::vector<std::string> log;
  std::mutex mu;
  auto c = bus.MakeCoordinatorTransport();
  ASSERT_TRUE(c->Start(Recording(&log, &mu)).ok());
  ControlRequestMsg req;
  req.op = "list";
  auto ok = client->Call(req, Deadline::InMillis(1000));
  ASSERT_TRUE(ok.ok());
  EXPECT_EQ(ok->body_json, "echo:list");
  c->Stop();
  EXPECT_EQ(client->Call(req, Deadline::InMillis(100)).status().code(), Code::kUnavailable);
}

}  // namespace
}  // namespace wla3::jobs
