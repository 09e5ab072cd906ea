#include "wla3/jobs/in_process_transport.h"

#include <condition_variable>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

namespace wla3::jobs {

struct InProcessBus::Impl {
  std::mutex mu;  // guards everything below except delivery_mu
  std::condition_variable cv;
  std::condition_variable idle_cv;
  std::deque<std::pair<std::string, std::function<void()>>> queue;  // topic, delivery
  bool busy = false;
  bool stopping = false;
  std::function<bool(const std::string&)> drop;

  uint64_t coordinator_token = 0;  // 0: no coordinator
  CoordinatorTransport::Handlers coordinator;
  struct WorkerEnd {
    uint64_t token = 0;
    WorkerTransport::Handlers handlers;
  };
  std::map<std::string, WorkerEnd> workers;
  struct ClientEnd {
    std::function<void(const JobStateMsg&)> on_state;
    std::function<void(const WorkerStatusMsg&)> on_status;
  };
  std::map<uint64_t, ClientEnd> clients;
  uint64_t next_token = 1;

  // Transient-local caches: the latest value per key of every live writer.
  std::map<std::string, WorkerStatusMsg> statuses;
  std::map<std::pair<std::string, int32_t>, AttemptReportMsg> reports;
  std::map<std::string, JobStateMsg> job_states;
  std::map<std::string, AssignmentMsg> assignments;

  // Held while a handler runs, so that an endpoint's Stop() waits for it.
  std::mutex delivery_mu;
  std::thread dispatcher;

  void Enqueue(std::string topic, std::function<void()> fn) {
    std::lock_guard<std::mutex> lock(mu);
    queue.emplace_back(std::move(topic), std::move(fn));
    cv.notify_one();
  }

  void Run() {
    std::unique_lock<std::mutex> lock(mu);
    for (;;) {
      cv.wait(lock, [&] { return stopping || !queue.empty(); });
      if (stopping && queue.empty()) return;
      auto item = std::move(queue.front());
      queue.pop_front();
      bool dropped = drop && drop(item.first);
      busy = true;
      lock.unlock();
      if (!dropped) {
        std::lock_guard<std::mutex> d(delivery_mu);
        item.second();
      }
      lock.lock();
      busy = false;
      if (queue.empty()) idle_cv.notify_all();
    }
  }

  // Delivery closures look the handler up when they run, so a message for an endpoint
  // that stopped in between is dropped, as DDS would.
  void DeliverStatusToAll(const WorkerStatusMsg& m) {
    Enqueue("worker_status", [this, m] {
      std::function<void(const WorkerStatusMsg&)> c;
      std::vector<std::function<void(const WorkerStatusMsg&)>> cs;
      {
        std::lock_guard<std::mutex> lock(mu);
        if (coordinator_token) c = coordinator.on_worker_status;
        for (auto& [t, e] : clients)
          if (e.on_status) cs.push_back(e.on_status);
      }
      if (c) c(m);
      for (auto& f : cs) f(m);
    });
  }
};

namespace {

class InProcessCoordinator final : public CoordinatorTransport {
 public:
  explicit InProcessCoordinator(std::shared_ptr<InProcessBus::Impl> bus) : bus_(std::move(bus)) {}
  ~InProcessCoordinator() override { Stop(); }

  Status Start(Handlers handlers) override {
    auto& b = *bus_;
    std::vector<WorkerStatusMsg> statuses;
    std::vector<AttemptReportMsg> reports;
    {
      std::lock_guard<std::mutex> lock(b.mu);
      if (b.coordinator_token != 0)
        return Status::AlreadyExists("a coordinator is already on this bus");
      token_ = b.next_token++;
      b.coordinator_token = token_;
      b.coordinator = std::move(handlers);
      for (auto& [k, v] : b.statuses) statuses.push_back(v);
      for (auto& [k, v] : b.reports) reports.push_back(v);
    }
    // A new reader receives what live writers hold (transient-local).
    for (auto& s : statuses) Forward(s);
    for (auto& r : reports) Forward(r);
    return Status::Ok();
  }

  Status PublishJobState(const JobStateMsg& state) override {
    auto& b = *bus_;
    {
      std::lock_guard<std::mutex> lock(b.mu);
      if (token_ == 0 || b.coordinator_token != token_)
        return Status::FailedPrecondition("stopped");
      b.job_states[state.job_id] = state;
    }
    b.Enqueue("job_state", [bp = &b, state] {
      std::vector<std::function<void(const JobStateMsg&)>> cs;
      {
        std::lock_guard<std::mutex> lock(bp->mu);
        for (auto& [t, e] : bp->clients)
          if (e.on_state) cs.push_back(e.on_state);
      }
      for (auto& f : cs) f(state);
    });
    return Status::Ok();
  }

  Status SendAssignment(const AssignmentMsg& a) override {
    auto& b = *bus_;
    {
      std::lock_guard<std::mutex> lock(b.mu);
      if (token_ == 0 || b.coordinator_token != token_)
        return Status::FailedPrecondition("stopped");
      b.assignments[a.worker_id] = a;
    }
    b.Enqueue("assignment", [bp = &b, a] {
      std::function<void(const AssignmentMsg&)> f;
      {
        std::lock_guard<std::mutex> lock(bp->mu);
        auto it = bp->workers.find(a.worker_id);
        if (it != bp->workers.end()) f = it->second.handlers.on_assignment;
      }
      if (f) f(a);
    });
    return Status::Ok();
  }

  void Stop() override {
    if (token_ == 0) return;
    auto& b = *bus_;
    std::lock_guard<std::mutex> d(b.delivery_mu);
    std::lock_guard<std::mutex> lock(b.mu);
    if (b.coordinator_token == token_) {
      b.coordinator_token = 0;
      b.coordinator = {};
      // The coordinator's writers are gone, and with them their transient-local data.
      b.job_states.clear();
      b.assignments.clear();
    }
    token_ = 0;
  }

 private:
  void Forward(const WorkerStatusMsg& s) {
    bus_->Enqueue("worker_status", [bp = bus_.get(), s, tok = token_] {
      std::function<void(const WorkerStatusMsg&)> f;
      {
        std::lock_guard<std::mutex> lock(bp->mu);
        if (bp->coordinator_token == tok) f = bp->coordinator.on_worker_status;
      }
      if (f) f(s);
    });
  }
  void Forward(const AttemptReportMsg& r) {
    bus_->Enqueue("attempt_report", [bp = bus_.get(), r, tok = token_] {
      std::function<void(const AttemptReportMsg&)> f;
      {
        std::lock_guard<std::mutex> lock(bp->mu);
        if (bp->coordinator_token == tok) f = bp->coordinator.on_report;
      }
      if (f) f(r);
    });
  }

  std::shared_ptr<InProcessBus::Impl> bus_;
  uint64_t token_ = 0;
};

class InProcessWorker final : public WorkerTransport {
 public:
  explicit InProcessWorker(std::shared_ptr<InProcessBus::Impl> bus) : bus_(std::move(bus)) {}
  ~InProcessWorker() override { Stop(); }

  Status Start(const std::string& worker_id, Handlers handlers) override {
    auto& b = *bus_;
    std::optional<AssignmentMsg> pending;
    {
      std::lock_guard<std::mutex> lock(b.mu);
      if (b.workers.count(worker_id))
        return Status::AlreadyExists("worker " + worker_id + " is already on this bus");
      token_ = b.next_token++;
      id_ = worker_id;
      b.workers[worker_id] = {token_, std::move(handlers)};
      auto it = b.assignments.find(worker_id);
      if (it != b.assignments.end()) pending = it->second;
    }
    if (pending) {
      b.Enqueue("assignment", [bp = &b, a = *pending] {
        std::function<void(const AssignmentMsg&)> f;
        {
          std::lock_guard<std::mutex> lock(bp->mu);
          auto it = bp->workers.find(a.worker_id);
          if (it != bp->workers.end()) f = it->second.handlers.on_assignment;
        }
        if (f) f(a);
      });
    }
    return Status::Ok();
  }

  Status PublishStatus(const WorkerStatusMsg& s) override {
    if (!Alive()) return Status::FailedPrecondition("worker endpoint stopped");
    {
      std::lock_guard<std::mutex> lock(bus_->mu);
      bus_->statuses[s.worker_id] = s;
    }
    bus_->DeliverStatusToAll(s);
    return Status::Ok();
  }

  Status PublishReport(const AttemptReportMsg& r) override {
    if (!Alive()) return Status::FailedPrecondition("worker endpoint stopped");
    {
      std::lock_guard<std::mutex> lock(bus_->mu);
      bus_->reports[{r.attempt_id, r.rank}] = r;
    }
    bus_->Enqueue("attempt_report", [bp = bus_.get(), r] {
      std::function<void(const AttemptReportMsg&)> f;
      {
        std::lock_guard<std::mutex> lock(bp->mu);
        if (bp->coordinator_token) f = bp->coordinator.on_report;
      }
      if (f) f(r);
    });
    return Status::Ok();
  }

  Expected<EchoReplyMsg> Echo(const EchoRequestMsg& request, Deadline deadline) override {
    if (!Alive()) return Status::FailedPrecondition("worker endpoint stopped");
    std::function<EchoReplyMsg(const EchoRequestMsg&)> f;
    std::function<bool(const std::string&)> drop;
    {
      std::lock_guard<std::mutex> lock(bus_->mu);
      if (bus_->coordinator_token) f = bus_->coordinator.on_echo;
      drop = bus_->drop;
    }
    if (!f) return Status::Unavailable("no coordinator reachable (in-process bus)");
    if (drop && drop("echo")) return Status::Timeout("echo: no reply before deadline");
    EchoReplyMsg reply = f(request);
    if (deadline.Expired()) return Status::Timeout("echo: reply arrived after the deadline");
    return reply;
  }

  void Stop() override {
    if (token_ == 0) return;
    auto& b = *bus_;
    std::lock_guard<std::mutex> d(b.delivery_mu);
    std::lock_guard<std::mutex> lock(b.mu);
    auto it = b.workers.find(id_);
    if (it != b.workers.end() && it->second.token == token_) b.workers.erase(it);
    token_ = 0;
  }

 private:
  bool Alive() {
    std::lock_guard<std::mutex> lock(bus_->mu);
    auto it = bus_->workers.find(id_);
    return token_ != 0 && it != bus_->workers.end() && it->second.token == token_;
  }

  std::shared_ptr<InProcessBus::Impl> bus_;
  uint64_t token_ = 0;
  std::string id_;
};

class InProcessClient final : public ClientTransport {
 public:
  explicit InProcessClient(std::shared_ptr<InProcessBus::Impl> bus) : bus_(std::move(bus)) {
    std::lock_guard<std::mutex> lock(bus_->mu);
    token_ = bus_->next_token++;
    bus_->clients[token_] = {};
  }
  ~InProcessClient() override {
    std::lock_guard<std::mutex> d(bus_->delivery_mu);
    std::lock_guard<std::mutex> lock(bus_->mu);
    bus_->clients.erase(token_);
  }

  Expected<ControlReplyMsg> Call(const ControlRequestMsg& request, Deadline deadline) override {
    std::function<ControlReplyMsg(const ControlRequestMsg&)> f;
    std::function<bool(const std::string&)> drop;
    {
      std::lock_guard<std::mutex> lock(bus_->mu);
      if (bus_->coordinator_token) f = bus_->coordinator.on_request;
      drop = bus_->drop;
    }
    if (!f) return Status::Unavailable("no coordinator reachable (in-process bus)");
    if (drop && drop("request")) return Status::Timeout("no reply before deadline");
    ControlReplyMsg reply = f(request);
    if (deadline.Expired()) return Status::Timeout("reply arrived after the deadline");
    return reply;
  }

  Status SubscribeJobStates(std::function<void(const JobStateMsg&)> on_state) override {
    std::vector<JobStateMsg> current;
    {
      std::lock_guard<std::mutex> lock(bus_->mu);
      bus_->clients[token_].on_state = on_state;
      for (auto& [k, v] : bus_->job_states) current.push_back(v);
    }
    for (auto& s : current) {
      bus_->Enqueue("job_state", [bp = bus_.get(), tok = token_, s] {
        std::function<void(const JobStateMsg&)> f;
        {
          std::lock_guard<std::mutex> lock(bp->mu);
          auto it = bp->clients.find(tok);
          if (it != bp->clients.end()) f = it->second.on_state;
        }
        if (f) f(s);
      });
    }
    return Status::Ok();
  }

  Status SubscribeWorkerStatus(std::function<void(const WorkerStatusMsg&)> on_status) override {
    std::vector<WorkerStatusMsg> current;
    {
      std::lock_guard<std::mutex> lock(bus_->mu);
      bus_->clients[token_].on_status = on_status;
      for (auto& [k, v] : bus_->statuses) current.push_back(v);
    }
    for (auto& s : current) {
      bus_->Enqueue("worker_status", [bp = bus_.get(), tok = token_, s] {
        std::function<void(const WorkerStatusMsg&)> f;
        {
          std::lock_guard<std::mutex> lock(bp->mu);
          auto it = bp->clients.find(tok);
          if (it != bp->clients.end()) f = it->second.on_status;
        }
        if (f) f(s);
      });
    }
    return Status::Ok();
  }

 private:
  std::shared_ptr<InProcessBus::Impl> bus_;
  uint64_t token_ = 0;
};

}  // namespace

InProcessBus::InProcessBus() : impl_(std::make_shared<Impl>()) {
  impl_->dispatcher = std::thread([impl = impl_.get()] { impl->Run(); });
}

InProcessBus::~InProcessBus() {
  {
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->stopping = true;
    impl_->cv.notify_all();
  }
  impl_->dispatcher.join();
}

std::unique_ptr<CoordinatorTransport> InProcessBus::MakeCoordinatorTransport() {
  return std::make_unique<InProcessCoordinator>(impl_);
}
std::unique_ptr<WorkerTransport> InProcessBus::MakeWorkerTransport() {
  return std::make_unique<InProcessWorker>(impl_);
}
std::unique_ptr<ClientTransport> InProcessBus::MakeClientTransport() {
  return std::make_unique<InProcessClient>(impl_);
}

void InProcessBus::KillWorker(const std::string& worker_id) {
  uint64_t matched = 0;  // the coordinator that could see the worker die
  {
    std::lock_guard<std::mutex> d(impl_->delivery_mu);
    std::lock_guard<std::mutex> lock(impl_->mu);
    impl_->workers.erase(worker_id);
    impl_->statuses.erase(worker_id);
    for (auto it = impl_->reports.begin(); it != impl_->reports.end();) {
      it = it->second.worker_id == worker_id ? impl_->reports.erase(it) : std::next(it);
    }
    matched = impl_->coordinator_token;
  }
  // As with DDS liveliness: only a coordinator that was running when the worker died
  // hears it lost; one started later never matched the dead worker's writer (even if
  // this delivery runs after it has started).
  impl_->Enqueue("worker_lost", [bp = impl_.get(), worker_id, matched] {
    std::function<void(const std::string&)> f;
    {
      std::lock_guard<std::mutex> lock(bp->mu);
      if (matched != 0 && bp->coordinator_token == matched) f = bp->coordinator.on_worker_lost;
    }
    if (f) f(worker_id);
  });
}

void InProcessBus::SetDropFilter(std::function<bool(const std::string& topic)> drop) {
  std::lock_guard<std::mutex> lock(impl_->mu);
  impl_->drop = std::move(drop);
}

bool InProcessBus::Flush(Deadline deadline) {
  std::unique_lock<std::mutex> lock(impl_->mu);
  return impl_->idle_cv.wait_until(lock, deadline.at(),
                                   [&] { return impl_->queue.empty() && !impl_->busy; });
}

}  // namespace wla3::jobs
