#include "wla3/jobs/dds_transport.h"

#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <thread>

#include "wla3/common/log.h"
#include "wla3/dds/endpoint.h"
#include "wla3/dds/rpc.h"
#include "wla3/dds/security.h"
#include "wla3/idl/control_topics.h"
#include "wla3_idl/control.h"
#include "wla3_idl/controlPubSubTypes.h"

namespace wla3::jobs {
namespace {

namespace ctl = ::wla3::control;
constexpr const char* kLog = "control";

using idl::kAssignmentTopic;
using idl::kEchoService;
using idl::kJobsService;
using idl::kJobStateTopic;
using idl::kReportTopic;
using idl::kWorkerStatusTopic;

static_assert(kControlVersion == ctl::kControlVersion,
              "control_messages.h and idl/control.idl disagree on the version");

dds::TopicQos LatestPerKey(int64_t lease_ms = 0) {
  dds::TopicQos q;
  q.reliable = true;
  q.transient_local = true;
  q.history_depth = 1;
  q.liveliness_lease_ms = lease_ms;
  return q;
}

// --- conversions (one pair per type; field lists mirror idl/control.idl) ---

ctl::WorkerStatus ToIdl(const WorkerStatusMsg& m) {
  ctl::WorkerStatus o;
  o.worker_id(m.worker_id);
  o.version(m.version);
  o.host(m.host);
  o.cores(m.cores);
  o.pid(m.pid);
  o.state(m.state);
  o.job_id(m.job_id);
  o.attempt_id(m.attempt_id);
  o.stage_index(m.stage_index);
  o.rank(m.rank);
  o.started_ms(m.started_ms);
  o.updated_ms(m.updated_ms);
  return o;
}
WorkerStatusMsg FromIdl(const ctl::WorkerStatus& i) {
  WorkerStatusMsg m;
  m.worker_id = i.worker_id();
  m.version = i.version();
  m.host = i.host();
  m.cores = i.cores();
  m.pid = i.pid();
  m.state = i.state();
  m.job_id = i.job_id();
  m.attempt_id = i.attempt_id();
  m.stage_index = i.stage_index();
  m.rank = i.rank();
  m.started_ms = i.started_ms();
  m.updated_ms = i.updated_ms();
  return m;
}

ctl::Assignment ToIdl(const AssignmentMsg& m) {
  ctl::Assignment o;
  o.worker_id(m.worker_id);
  o.version(m.version);
  o.action(m.action);
  o.attempt_id(m.attempt_id);
  o.job_id(m.job_id);
  o.stage_index(m.stage_index);
  o.stage_name(m.stage_name);
  o.stage_kind(m.stage_kind);
  o.options_json(m.options_json);
  o.rank(m.rank);
  o.world(m.world);
  o.generation(m.generation);
  o.peers(m.peers);
  o.seed(m.seed);
  o.artifact_dir(m.artifact_dir);
  o.resume_path(m.resume_path);
  o.resume_step(m.resume_step);
  o.issued_ms(m.issued_ms);
  return o;
}
AssignmentMsg FromIdl(const ctl::Assignment& i) {
  AssignmentMsg m;
  m.worker_id = i.worker_id();
  m.version = i.version();
  m.action = i.action();
  m.attempt_id = i.attempt_id();
  m.job_id = i.job_id();
  m.stage_index = i.stage_index();
  m.stage_name = i.stage_name();
  m.stage_kind = i.stage_kind();
  m.options_json = i.options_json();
  m.rank = i.rank();
  m.world = i.world();
  m.generation = i.generation();
  m.peers = i.peers();
  m.seed = i.seed();
  m.artifact_dir = i.artifact_dir();
  m.resume_path = i.resume_path();
  m.resume_step = i.resume_step();
  m.issued_ms = i.issued_ms();
  return m;
}

ctl::AttemptReport ToIdl(const AttemptReportMsg& m) {
  ctl::AttemptReport o;
  o.attempt_id(m.attempt_id);
  o.rank(m.rank);
  o.version(m.version);
  o.worker_id(m.worker_id);
  o.job_id(m.job_id);
  o.stage_index(m.stage_index);
  o.state(m.state);
  o.step(m.step);
  o.total(m.total);
  o.unit(m.unit);
  o.metrics_json(m.metrics_json);
  o.result_json(m.result_json);
  o.message(m.message);
  o.checkpoint_path(m.checkpoint_path);
  o.checkpoint_step(m.checkpoint_step);
  o.updated_ms(m.updated_ms);
  return o;
}
AttemptReportMsg FromIdl(const ctl::AttemptReport& i) {
  AttemptReportMsg m;
  m.attempt_id = i.attempt_id();
  m.rank = i.rank();
  m.version = i.version();
  m.worker_id = i.worker_id();
  m.job_id = i.job_id();
  m.stage_index = i.stage_index();
  m.state = i.state();
  m.step = i.step();
  m.total = i.total();
  m.unit = i.unit();
  m.metrics_json = i.metrics_json();
  m.result_json = i.result_json();
  m.message = i.message();
  m.checkpoint_path = i.checkpoint_path();
  m.checkpoint_step = i.checkpoint_step();
  m.updated_ms = i.updated_ms();
  return m;
}

ctl::JobState ToIdl(const JobStateMsg& m) {
  ctl::JobState o;
  o.job_id(m.job_id);
  o.version(m.version);
  o.name(m.name);
  o.state(m.state);
  o.stage_index(m.stage_index);
  o.stage_count(m.stage_count);
  o.stage_name(m.stage_name);
  o.stage_state(m.stage_state);
  o.step(m.step);
  o.total(m.total);
  o.unit(m.unit);
  o.rate(m.rate);
  o.metrics_json(m.metrics_json);
  o.message(m.message);
  o.result_json(m.result_json);
  o.seq(m.seq);
  o.updated_ms(m.updated_ms);
  return o;
}
JobStateMsg FromIdl(const ctl::JobState& i) {
  JobStateMsg m;
  m.job_id = i.job_id();
  m.version = i.version();
  m.name = i.name();
  m.state = i.state();
  m.stage_index = i.stage_index();
  m.stage_count = i.stage_count();
  m.stage_name = i.stage_name();
  m.stage_state = i.stage_state();
  m.step = i.step();
  m.total = i.total();
  m.unit = i.unit();
  m.rate = i.rate();
  m.metrics_json = i.metrics_json();
  m.message = i.message();
  m.result_json = i.result_json();
  m.seq = i.seq();
  m.updated_ms = i.updated_ms();
  return m;
}

ctl::ControlRequest ToIdl(const ControlRequestMsg& m) {
  ctl::ControlRequest o;
  o.request_id(m.request_id);
  o.client_id(m.client_id);
  o.version(m.version);
  o.op(m.op);
  o.job_id(m.job_id);
  o.spec_name(m.spec_name);
  o.spec_text(m.spec_text);
  o.args_json(m.args_json);
  return o;
}
ControlRequestMsg FromIdl(const ctl::ControlRequest& i) {
  ControlRequestMsg m;
  m.request_id = i.request_id();
  m.client_id = i.client_id();
  m.version = i.version();
  m.op = i.op();
  m.job_id = i.job_id();
  m.spec_name = i.spec_name();
  m.spec_text = i.spec_text();
  m.args_json = i.args_json();
  return m;
}

ctl::ControlReply ToIdl(const ControlReplyMsg& m) {
  ctl::ControlReply o;
  o.request_id(m.request_id);
  o.client_id(m.client_id);
  o.version(m.version);
  o.code(m.code);
  o.message(m.message);
  o.body_json(m.body_json);
  return o;
}
ControlReplyMsg FromIdl(const ctl::ControlReply& i) {
  ControlReplyMsg m;
  m.request_id = i.request_id();
  m.client_id = i.client_id();
  m.version = i.version();
  m.code = i.code();
  m.message = i.message();
  m.body_json = i.body_json();
  return m;
}

ctl::EchoRequest ToIdl(const EchoRequestMsg& m) {
  ctl::EchoRequest o;
  o.request_id(m.request_id);
  o.client_id(m.client_id);
  o.version(m.version);
  o.echo_payload(m.echo_payload);
  o.payload(m.payload);
  return o;
}
EchoRequestMsg FromIdl(const ctl::EchoRequest& i) {
  EchoRequestMsg m;
  m.request_id = i.request_id();
  m.client_id = i.client_id();
  m.version = i.version();
  m.echo_payload = i.echo_payload();
  m.payload = i.payload();
  return m;
}

ctl::EchoReply ToIdl(const EchoReplyMsg& m) {
  ctl::EchoReply o;
  o.request_id(m.request_id);
  o.client_id(m.client_id);
  o.version(m.version);
  o.received_bytes(m.received_bytes);
  o.payload(m.payload);
  return o;
}
EchoReplyMsg FromIdl(const ctl::EchoReply& i) {
  EchoReplyMsg m;
  m.request_id = i.request_id();
  m.client_id = i.client_id();
  m.version = i.version();
  m.received_bytes = i.received_bytes();
  m.payload = i.payload();
  return m;
}

using StatusW = dds::Writer<ctl::WorkerStatusPubSubType>;
using StatusR = dds::Reader<ctl::WorkerStatusPubSubType>;
using AssignW = dds::Writer<ctl::AssignmentPubSubType>;
using AssignR = dds::Reader<ctl::AssignmentPubSubType>;
using ReportW = dds::Writer<ctl::AttemptReportPubSubType>;
using ReportR = dds::Reader<ctl::AttemptReportPubSubType>;
using StateW = dds::Writer<ctl::JobStatePubSubType>;
using StateR = dds::Reader<ctl::JobStatePubSubType>;
using JobsServer = dds::RpcServer<ctl::ControlRequestPubSubType, ctl::ControlReplyPubSubType>;
using JobsClient = dds::RpcClient<ctl::ControlRequestPubSubType, ctl::ControlReplyPubSubType>;
using EchoServer = dds::RpcServer<ctl::EchoRequestPubSubType, ctl::EchoReplyPubSubType>;
using EchoClient = dds::RpcClient<ctl::EchoRequestPubSubType, ctl::EchoReplyPubSubType>;

std::string Where(const DdsTransportOptions& o) {
  std::string s =
      "DDS domain " + std::to_string(o.participant.domain) + ", profile " + o.participant.profile;
  if (!o.participant.discovery_server.empty())
    s += ", discovery server " + o.participant.discovery_server;
  return s;
}

// Runs queued work on one thread of its own, so that DDS listener threads only enqueue
// and never wait for the coordinator's lock (a listener blocked behind a slow store
// write would delay other samples on the same receive thread).
class Dispatcher {
 public:
  Dispatcher() : thread_([this] { Run(); }) {}
  ~Dispatcher() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void Post(std::function<void()> fn) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (stop_) return;
      queue_.push_back(std::move(fn));
    }
    cv_.notify_one();
  }

 private:
  void Run() {
    std::unique_lock<std::mutex> lock(mu_);
    for (;;) {
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping, and drained
      auto fn = std::move(queue_.front());
      queue_.pop_front();
      lock.unlock();
      fn();
      lock.lock();
    }
  }
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> queue_;
  bool stop_ = false;
  std::thread thread_;
};

class DdsCoordinator final : public CoordinatorTransport {
 public:
  explicit DdsCoordinator(DdsTransportOptions o) : options_(std::move(o)) {}
  ~DdsCoordinator() override { Stop(); }

  Status Init() {
    dds::ParticipantOptions po = options_.participant;
    if (po.name == "wla3") po.name = "wla3-coordinator";
    WLA3_ASSIGN_OR_RETURN(participant_, dds::Participant::Create(po));
    WLA3_ASSIGN_OR_RETURN(state_w_, StateW::Create(*participant_, kJobStateTopic, LatestPerKey()));
    WLA3_ASSIGN_OR_RETURN(assign_w_,
                          AssignW::Create(*participant_, kAssignmentTopic, LatestPerKey()));
    return Status::Ok();
  }

  Status Start(Handlers h) override {
    handlers_ = std::move(h);
    dispatcher_ = std::make_unique<Dispatcher>();
    auto& p = *participant_;
    dds::ReaderEvents ev;
    ev.on_writer_lost = [this](const std::string& guid) {
      std::string worker;
      {
        std::lock_guard<std::mutex> lock(mu_);
        auto it = guid_to_worker_.find(guid);
        if (it == guid_to_worker_.end()) return;
        worker = it->second;
        // A newer incarnation of the same worker has its own writer: only the current
        // writer's loss is the worker's loss.
        auto cur = worker_guid_.find(worker);
        if (cur == worker_guid_.end() || cur->second != guid) return;
      }
      dispatcher_->Post([this, worker] { handlers_.on_worker_lost(worker); });
    };
    ev.on_writer_alive = [this](const std::string& guid) {
      // A writer whose lease ran out (a stalled host) and that asserts itself again:
      // its worker is back, in the state it last announced.
      std::optional<WorkerStatusMsg> last;
      {
        std::lock_guard<std::mutex> lock(mu_);
        auto it = last_status_.find(guid);
        if (it != last_status_.end() && worker_guid_[it->second.worker_id] == guid)
          last = it->second;
      }
      if (last) dispatcher_->Post([this, s = *last] { handlers_.on_worker_status(s); });
    };
    WLA3_ASSIGN_OR_RETURN(status_r_,
                          StatusR::Create(
                              p, kWorkerStatusTopic, LatestPerKey(options_.liveliness_lease_ms),
                              [this](const ctl::WorkerStatus& s, const dds::SampleMeta& meta) {
                                if (s.version() != kControlVersion) return;
                                if (!FromWorker(meta.writer_guid, s.worker_id(), "a worker status"))
                                  return;
                                WorkerStatusMsg m = FromIdl(s);
                                {
                                  std::lock_guard<std::mutex> lock(mu_);
                                  guid_to_worker_[meta.writer_guid] = s.worker_id();
                                  worker_guid_[s.worker_id()] = meta.writer_guid;
                                  last_status_[meta.writer_guid] = m;
                                }
                                dispatcher_->Post([this, m] { handlers_.on_worker_status(m); });
                              },
                              ev));
    WLA3_ASSIGN_OR_RETURN(
        report_r_,
        ReportR::Create(p, kReportTopic, LatestPerKey(),
                        [this](const ctl::AttemptReport& r, const dds::SampleMeta& meta) {
                          if (r.version() != kControlVersion) return;
                          if (!FromWorker(meta.writer_guid, r.worker_id(), "an attempt report"))
                            return;
                          dispatcher_->Post([this, m = FromIdl(r)] { handlers_.on_report(m); });
                        }));
    const double rate = options_.max_requests_per_s;
    WLA3_ASSIGN_OR_RETURN(
        jobs_s_, JobsServer::Create(
                     p, kJobsService,
                     [this](const ctl::ControlRequest& r) {
                       return ToIdl(handlers_.on_request(FromIdl(r)));
                     },
                     dds::RpcLimits{.requests_per_s = rate},
                     [rate](const ctl::ControlRequest& r) {
                       ctl::ControlReply rep;
                       rep.version(kControlVersion);
                       rep.code(std::string(CodeName(Code::kUnavailable)));
                       std::ostringstream m;
                       m << "too many requests from this client: more than " << rate
                         << " per second (wla3-coordinator --max-requests-per-s); slow down and "
                            "retry";
                       rep.message(m.str());
                       WLA3_LOG(kWarning, "coordinator")
                           << "client " << r.client_id().substr(0, 64) << " sends more than "
                           << rate << " requests per second; refusing the excess";
                       return rep;
                     }));
    WLA3_ASSIGN_OR_RETURN(echo_s_,
                          EchoServer::Create(p, kEchoService, [this](const ctl::EchoRequest& r) {
                            return ToIdl(handlers_.on_echo(FromIdl(r)));
                          }));
    return Status::Ok();
  }

  Status PublishJobState(const JobStateMsg& s) override {
    if (!state_w_) return Status::FailedPrecondition("transport stopped");
    return state_w_->Write(ToIdl(s));
  }
  Status SendAssignment(const AssignmentMsg& a) override {
    if (!assign_w_) return Status::FailedPrecondition("transport stopped");
    return assign_w_->Write(ToIdl(a));
  }

  void Stop() override {
    // Readers and servers first: no handler runs once they are gone.
    echo_s_.reset();
    jobs_s_.reset();
    report_r_.reset();
    status_r_.reset();
    dispatcher_.reset();  // runs what was queued, then joins
    state_w_.reset();
    assign_w_.reset();
    participant_.reset();
  }

 private:
  // Under the secure profile a worker writes only as itself: DDS access control lets
  // every worker identity write statuses and reports, so the coordinator checks that the
  // writer authenticated as the worker the sample names (dds::GuidBelongsTo). A refusal
  // is logged, once per writer and claim, with the identity the writer proved.
  bool FromWorker(const std::string& writer_guid, const std::string& worker_id, const char* what) {
    if (participant_->options().profile != "secure") return true;
    if (dds::GuidBelongsTo(writer_guid, worker_id)) return true;
    std::string proved = "an identity that is no known worker";
    std::lock_guard<std::mutex> lock(mu_);
    for (const auto& [guid, worker] : guid_to_worker_)
      if (dds::GuidBelongsTo(writer_guid, worker)) proved = "identity '" + worker + "'";
    if (refused_.insert(writer_guid + "/" + worker_id + "/" + what).second)
      WLA3_LOG(kWarning, kLog) << "refused " << what << " naming worker '" << worker_id
                               << "' from writer " << writer_guid << ", authenticated as " << proved
                               << " (a worker writes only as itself)";
    return false;
  }

  DdsTransportOptions options_;
  Handlers handlers_;
  std::mutex mu_;
  std::set<std::string> refused_;  // FromWorker's logged refusals
  std::map<std::string, std::string> guid_to_worker_;
  std::map<std::string, std::string> worker_guid_;
  std::map<std::string, WorkerStatusMsg> last_status_;  // by writer guid
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<Dispatcher> dispatcher_;
  std::unique_ptr<StateW> state_w_;
  std::unique_ptr<AssignW> assign_w_;
  std::unique_ptr<StatusR> status_r_;
  std::unique_ptr<ReportR> report_r_;
  std::unique_ptr<JobsServer> jobs_s_;
  std::unique_ptr<EchoServer> echo_s_;
};

class DdsWorker final : public WorkerTransport {
 public:
  explicit DdsWorker(DdsTransportOptions o) : options_(std::move(o)) {}
  ~DdsWorker() override { Stop(); }

  Status Init() {
    dds::ParticipantOptions po = options_.participant;
    if (po.name == "wla3") po.name = "wla3-worker";
    WLA3_ASSIGN_OR_RETURN(participant_, dds::Participant::Create(po));
    WLA3_ASSIGN_OR_RETURN(status_w_, StatusW::Create(*participant_, kWorkerStatusTopic,
                                                     LatestPerKey(options_.liveliness_lease_ms)));
    WLA3_ASSIGN_OR_RETURN(report_w_, ReportW::Create(*participant_, kReportTopic, LatestPerKey()));
    WLA3_ASSIGN_OR_RETURN(echo_c_, EchoClient::Create(*participant_, kEchoService));
    return Status::Ok();
  }

  Status Start(const std::string& worker_id, Handlers h) override {
    worker_id_ = worker_id;
    handlers_ = std::move(h);
    WLA3_ASSIGN_OR_RETURN(assign_r_,
                          AssignR::Create(*participant_, kAssignmentTopic, LatestPerKey(),
                                          [this](const ctl::Assignment& a, const dds::SampleMeta&) {
                                            if (a.version() != kControlVersion) return;
                                            if (a.worker_id() != worker_id_) return;
                                            handlers_.on_assignment(FromIdl(a));
                                          }));
    return Status::Ok();
  }

  Status PublishStatus(const WorkerStatusMsg& s) override {
    if (!status_w_) return Status::FailedPrecondition("transport stopped");
    return status_w_->Write(ToIdl(s));
  }
  Status PublishReport(const AttemptReportMsg& r) override {
    if (!report_w_) return Status::FailedPrecondition("transport stopped");
    return report_w_->Write(ToIdl(r));
  }
  Expected<EchoReplyMsg> Echo(const EchoRequestMsg& request, Deadline deadline) override {
    if (!echo_c_) return Status::FailedPrecondition("transport stopped");
    auto reply = echo_c_->Call(ToIdl(request), deadline);
    if (!reply.ok()) {
      if (reply.status().code() == Code::kUnavailable)
        return Status::Unavailable("no coordinator reachable for the echo probe (" +
                                   Where(options_) + ")");
      return reply.status();
    }
    return FromIdl(*reply);
  }

  void Stop() override {
    // The last report (a finished or handed-back attempt) must reach the coordinator
    // before the participant leaves: an unacknowledged sample goes with its writer, and
    // the coordinator, seeing the worker vanish first, would count a drained attempt as
    // lost. Bounded, so a coordinator that is gone costs at most these waits.
    if (report_w_) (void)report_w_->WaitForAcknowledgments(Deadline::InMillis(5000));
    if (status_w_) (void)status_w_->WaitForAcknowledgments(Deadline::InMillis(1000));
    assign_r_.reset();
    echo_c_.reset();
    report_w_.reset();
    status_w_.reset();
    participant_.reset();
  }

 private:
  DdsTransportOptions options_;
  std::string worker_id_;
  Handlers handlers_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<StatusW> status_w_;
  std::unique_ptr<ReportW> report_w_;
  std::unique_ptr<EchoClient> echo_c_;
  std::unique_ptr<AssignR> assign_r_;
};

class DdsClient final : public ClientTransport {
 public:
  explicit DdsClient(DdsTransportOptions o) : options_(std::move(o)) {}
  ~DdsClient() override {
    state_r_.reset();
    status_r_.reset();
    jobs_c_.reset();
    participant_.reset();
  }

  Status Init() {
    dds::ParticipantOptions po = options_.participant;
    if (po.name == "wla3") po.name = "wla3-cli";
    WLA3_ASSIGN_OR_RETURN(participant_, dds::Participant::Create(po));
    WLA3_ASSIGN_OR_RETURN(jobs_c_, JobsClient::Create(*participant_, kJobsService));
    return Status::Ok();
  }

  Expected<ControlReplyMsg> Call(const ControlRequestMsg& request, Deadline deadline) override {
    auto reply = jobs_c_->Call(ToIdl(request), deadline);
    if (!reply.ok()) {
      if (reply.status().code() == Code::kUnavailable)
        return Status::Unavailable("no coordinator reachable (" + Where(options_) +
                                   "): is wla3-coordinator running with the same --domain "
                                   "and --profile?");
      if (reply.status().code() == Code::kTimeout)
        return Status::Timeout("the coordinator did not reply in time (" + Where(options_) + ")");
      return reply.status();
    }
    if (reply->version() != kControlVersion)
      return Status::FailedPrecondition("the coordinator speaks control version " +
                                        std::to_string(reply->version()) + ", this CLI " +
                                        std::to_string(kControlVersion));
    return FromIdl(*reply);
  }

  Status SubscribeJobStates(std::function<void(const JobStateMsg&)> on_state) override {
    WLA3_ASSIGN_OR_RETURN(
        state_r_, StateR::Create(*participant_, kJobStateTopic, LatestPerKey(),
                                 [on_state](const ctl::JobState& s, const dds::SampleMeta&) {
                                   if (s.version() != kControlVersion) return;
                                   on_state(FromIdl(s));
                                 }));
    return Status::Ok();
  }

  Status SubscribeWorkerStatus(std::function<void(const WorkerStatusMsg&)> on_status) override {
    WLA3_ASSIGN_OR_RETURN(
        status_r_, StatusR::Create(*participant_, kWorkerStatusTopic,
                                   LatestPerKey(options_.liveliness_lease_ms),
                                   [on_status](const ctl::WorkerStatus& s, const dds::SampleMeta&) {
                                     if (s.version() != kControlVersion) return;
                                     on_status(FromIdl(s));
                                   }));
    return Status::Ok();
  }

 private:
  DdsTransportOptions options_;
  std::unique_ptr<dds::Participant> participant_;
  std::unique_ptr<JobsClient> jobs_c_;
  std::unique_ptr<StateR> state_r_;
  std::unique_ptr<StatusR> status_r_;
};

}  // namespace

Status DdsTransportOptions::Validate() const {
  WLA3_RETURN_IF_ERROR(participant.Validate());
  if (liveliness_lease_ms < 200 || liveliness_lease_ms > 600000)
    return Status::InvalidArgument(
        "Violated constraint: 200 <= liveliness_lease_ms <= 600000 (got " +
        std::to_string(liveliness_lease_ms) + ")");
  if (!(max_requests_per_s >= 0))
    return Status::InvalidArgument("Violated constraint: max_requests_per_s >= 0");
  return Status::Ok();
}

Expected<std::unique_ptr<CoordinatorTransport>> MakeDdsCoordinatorTransport(
    const DdsTransportOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  auto t = std::make_unique<DdsCoordinator>(options);
  WLA3_RETURN_IF_ERROR(t->Init());
  return std::unique_ptr<CoordinatorTransport>(std::move(t));
}

Expected<std::unique_ptr<WorkerTransport>> MakeDdsWorkerTransport(
    const DdsTransportOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  auto t = std::make_unique<DdsWorker>(options);
  WLA3_RETURN_IF_ERROR(t->Init());
  return std::unique_ptr<WorkerTransport>(std::move(t));
}

Expected<std::unique_ptr<ClientTransport>> MakeDdsClientTransport(
    const DdsTransportOptions& options) {
  WLA3_RETURN_IF_ERROR(options.Validate());
  auto t = std::make_unique<DdsClient>(options);
  WLA3_RETURN_IF_ERROR(t->Init());
  return std::unique_ptr<ClientTransport>(std::move(t));
}

}  // namespace wla3::jobs
