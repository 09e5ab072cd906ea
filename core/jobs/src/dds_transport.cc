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
#include "wla3/jobs/control_idl.h"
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
