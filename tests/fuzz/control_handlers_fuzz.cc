// Fuzz target: the coordinator's receive handlers (Scheduler::HandleWorkerStatus,
// HandleReport, HandleRequest, HandleEcho, HandleWorkerLost), fed samples decoded from raw
// CDR bytes as the DDS transport decodes them (dds::CheckedType, then jobs::FromIdl),
// with scheduling passes (Tick) between them, as a coordinator running for a long time
// sees them from any participant.
//
// An input is a sequence of records: [kind: 1 byte][length: 2 bytes, little-endian]
// [length bytes]. The kind picks a WorkerStatus, AttemptReport, ControlRequest or
// EchoRequest (the bytes are its CDR payload, encapsulation header included), a lost
// worker (the bytes are its id) or a Tick. Every record must be handled or refused; a
// crash, an uncaught exception or a sanitizer report is a bug.
//
// The Scheduler keeps its state from one input to the next (a real coordinator does), on
// a SQLite store in a tmpfs folder; it starts afresh every kInputsPerStore inputs so that
// the store stays small. Its transport sends nothing. Not covered here: the worker's
// assignment handler, which starts stage processes.
#include <unistd.h>

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "cdr_records.h"
#include "fuzz_files.h"
#include "wla3/coordinator/job_store.h"
#include "wla3/coordinator/scheduler.h"
#include "wla3/jobs/artifact_transfer.h"
#include "wla3/jobs/control_idl.h"
#include "wla3/jobs/transport.h"
#include "wla3_idl/controlPubSubTypes.h"

namespace {

namespace ctl = ::wla3::control;
namespace jobs = ::wla3::jobs;
using wla3::coordinator::JobStore;
using wla3::coordinator::Scheduler;
using wla3::coordinator::SchedulerOptions;

enum Kind : uint8_t { kStatus, kReport, kRequest, kEcho, kLost, kTick, kKinds };

constexpr int kInputsPerStore = 500;

// Sends nothing: what the handlers publish is not under test here.
class NullTransport final : public jobs::CoordinatorTransport {
 public:
  wla3::Status Start(Handlers) override { return wla3::Status::Ok(); }
  wla3::Status PublishJobState(const jobs::JobStateMsg&) override { return wla3::Status::Ok(); }
  wla3::Status SendAssignment(const jobs::AssignmentMsg&) override { return wla3::Status::Ok(); }
  void Stop() override {}
};

// One coordinator: store, transport and scheduler in a folder of its own.
struct Coordinator {
  explicit Coordinator(const std::string& dir) {
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    auto s = JobStore::Open(dir + "/jobs.db");
    if (!s.ok()) __builtin_trap();
    store = std::move(s).value();
    SchedulerOptions o;
    o.artifact_dir = dir + "/artifacts";
    o.adopt_grace_ms = 0;
    o.finishing_grace_ms = 0;
    // Few unfinished jobs, so that a scheduling pass stays short (no worker runs the
    // queued ones) and the refusal beyond the bound is fuzzed too.
    o.max_unfinished_jobs = 16;
    std::filesystem::create_directories(o.artifact_dir);
    scheduler = std::make_unique<Scheduler>(o, store.get(), &transport);
  }
  std::unique_ptr<JobStore> store;
  NullTransport transport;
  std::unique_ptr<Scheduler> scheduler;
};

void Handle(Scheduler& s, uint8_t kind, const uint8_t* data, size_t size) {
  switch (kind % kKinds) {
    case kStatus: {
      ctl::WorkerStatus m;
      if (wla3::fuzz::DecodeCdr<ctl::WorkerStatusPubSubType>(data, size, &m))
        s.HandleWorkerStatus(jobs::FromIdl(m));
      break;
    }
    case kReport: {
      ctl::AttemptReport m;
      if (wla3::fuzz::DecodeCdr<ctl::AttemptReportPubSubType>(data, size, &m))
        s.HandleReport(jobs::FromIdl(m));
      break;
    }
    case kRequest: {
      ctl::ControlRequest m;
      if (wla3::fuzz::DecodeCdr<ctl::ControlRequestPubSubType>(data, size, &m))
        (void)s.HandleRequest(jobs::FromIdl(m));
      break;
    }
    case kEcho: {
      ctl::EchoRequest m;
      if (wla3::fuzz::DecodeCdr<ctl::EchoRequestPubSubType>(data, size, &m))
        (void)s.HandleEcho(jobs::FromIdl(m));
      break;
    }
    case kLost:
      s.HandleWorkerLost(std::string(reinterpret_cast<const char*>(data), size));
      break;
    case kTick:
      s.Tick();
      break;
  }
}

// --- seeds: a cluster's life in records ---

jobs::WorkerStatusMsg Worker(const std::string& id, const std::string& state) {
  jobs::WorkerStatusMsg w;
  w.worker_id = id;
  w.host = "h";
  w.cores = 2;
  w.pid = 100;
  w.state = state;
  w.started_ms = 1;
  return w;
}
jobs::ControlRequestMsg Request(const std::string& op, const std::string& job = "",
                                const std::string& spec = "", const std::string& args = "{}") {
  jobs::ControlRequestMsg r;
  r.request_id = op + job;
  r.client_id = "fuzz";
  r.op = op;
  r.job_id = job;
  r.spec_name = spec.empty() ? "" : "seed.yaml";
  r.spec_text = spec;
  r.args_json = args;
  return r;
}
jobs::AttemptReportMsg Report(const std::string& worker, int rank, const std::string& state) {
  jobs::AttemptReportMsg r;
  r.attempt_id = "job-1.s0.a1";
  r.rank = rank;
  r.worker_id = worker;
  r.job_id = "job-1";
  r.state = state;
  r.step = 2;
  r.total = 2;
  r.unit = "rounds";
  r.metrics_json = "{\"loss\": 0.5}";
  r.result_json = state == jobs::kReportSucceeded ? "{\"rounds\": 2}" : "";
  return r;
}

void WriteSeeds(const std::string& dir) {
  const std::string spec =
      "version: 1\nname: seed\npipeline:\n  - stage: doctor\n    world_size: {min: 1, max: 2}\n"
      "    options: {rounds: 2}\n";
  std::vector<uint8_t> life;
  for (const char* w : {"w1", "w2"})
    wla3::fuzz::AppendRecord<ctl::WorkerStatusPubSubType>(
        &life, kStatus, jobs::ToIdl(Worker(w, jobs::kWorkerIdle)));
  wla3::fuzz::AppendRecord<ctl::ControlRequestPubSubType>(
      &life, kRequest, jobs::ToIdl(Request(jobs::kOpSubmit, "", spec)));
  wla3::fuzz::AppendRawRecord(&life, kTick, "");
  for (const char* w : {"w1", "w2"}) {
    jobs::WorkerStatusMsg busy = Worker(w, jobs::kWorkerBusy);
    busy.job_id = "job-1";
    busy.attempt_id = "job-1.s0.a1";
    busy.rank = w[1] - '1';
    wla3::fuzz::AppendRecord<ctl::WorkerStatusPubSubType>(&life, kStatus, jobs::ToIdl(busy));
  }
  wla3::fuzz::AppendRecord<ctl::AttemptReportPubSubType>(
      &life, kReport, jobs::ToIdl(Report("w1", 0, jobs::kReportRunning)));
  for (const char* op : {jobs::kOpStatus, jobs::kOpMetrics, jobs::kOpLogs, jobs::kOpFiles})
    wla3::fuzz::AppendRecord<ctl::ControlRequestPubSubType>(&life, kRequest,
                                                            jobs::ToIdl(Request(op, "job-1")));
  wla3::fuzz::AppendRecord<ctl::AttemptReportPubSubType>(
      &life, kReport, jobs::ToIdl(Report("w1", 0, jobs::kReportSucceeded)));
  wla3::fuzz::AppendRecord<ctl::AttemptReportPubSubType>(
      &life, kReport, jobs::ToIdl(Report("w2", 1, jobs::kReportFailed)));
  wla3::fuzz::AppendRawRecord(&life, kLost, "w2");
  wla3::fuzz::AppendRawRecord(&life, kTick, "");
  for (const char* op : {jobs::kOpList, jobs::kOpWorkers})
    wla3::fuzz::AppendRecord<ctl::ControlRequestPubSubType>(&life, kRequest,
                                                            jobs::ToIdl(Request(op)));
  wla3::fuzz::AppendRecord<ctl::ControlRequestPubSubType>(
      &life, kRequest,
      jobs::ToIdl(Request(jobs::kOpFetch, "job-1", "", "{\"path\": \"0-doctor/result.json\"}")));
  wla3::fuzz::AppendRecord<ctl::ControlRequestPubSubType>(
      &life, kRequest, jobs::ToIdl(Request(jobs::kOpCancel, "job-1")));
  jobs::EchoRequestMsg echo;
  echo.payload = {1, 2, 3};
  wla3::fuzz::AppendRecord<ctl::EchoRequestPubSubType>(&life, kEcho, jobs::ToIdl(echo));
  wla3::fuzz::WriteSeed(dir, "life", life);
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  if (const char* dir = wla3::fuzz::SeedDir()) WriteSeeds(dir);
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string dir = [] {
    static std::string removed_at_exit = "/dev/shm/wla3-fuzz-control-" + std::to_string(getpid());
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(removed_at_exit, ec);
    });
    return removed_at_exit;
  }();
  static std::unique_ptr<Coordinator> coordinator;
  static int inputs = 0;
  if (!coordinator || ++inputs % kInputsPerStore == 0) {
    coordinator.reset();
    coordinator = std::make_unique<Coordinator>(dir);
  }
  wla3::fuzz::ForEachRecord(data, size, [](uint8_t kind, const uint8_t* bytes, size_t n) {
    Handle(*coordinator->scheduler, kind, bytes, n);
  });
  return 0;
}
