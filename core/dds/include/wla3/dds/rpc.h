// Request/reply over two topics, "<service>/request" and "<service>/reply".
//
// ReqPS and RepPS are fastddsgen PubSubTypes whose sample types both have string
// fields `request_id` and `client_id`. A client stamps both on every request; the
// server copies them into the reply; each client keeps only replies addressed to it.
//
//   RpcClient<JobRequestPubSubType, JobReplyPubSubType> client(...);
//   Expected<JobReply> reply = client.Call(request, Deadline::InMillis(3000));
//
// Delivery: a request can be lost even after both sides report a match. Discovery is
// not symmetric (the server's reply writer may not have matched the client's reader
// yet), and after a server is killed its endpoints stay matched until its lease
// expires, so a request may go to a dead server while the restarted one has not
// matched yet. So a client resends an unanswered request, with the same request_id, at
// growing intervals until its deadline; the server answers a request_id it has already
// handled from a cache of recent replies, without running the handler again. A call
// is therefore executed at most once per server process, whatever the retries.
//
// Thread-safety: Call() may be used from several threads at once. The server's handler
// runs on a thread of the server's own, one request at a time, never on a DDS receive
// thread: the receive thread only stores a sample in the reader's history, so however
// slow the handler or fast a client, other readers of the participant keep receiving, and
// a client that writes faster than the server serves overwrites only its own queued
// requests (RpcRequestQos: the history keeps each client's latest 16) without them being
// deserialized at all.
//
// Flow control (RpcLimits): a server may bound the requests it handles per client
// participant, so that one client sending as fast as it can does not starve the others.
#pragma once

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>

#include "wla3/common/clock.h"
#include "wla3/common/hash.h"
#include "wla3/common/status.h"
#include "wla3/dds/endpoint.h"

namespace wla3::dds {

// Requests and replies are reliable and volatile; depth bounds what a burst may queue.
inline TopicQos RpcQos() {
  return TopicQos{.reliable = true, .transient_local = false, .history_depth = 64};
}
// Requests whose type is keyed by client_id (control.idl ControlRequest): the server's
// reader keeps the latest 16 of each client, for at most 1024 clients and 16 384
// samples at once, so a burst from one client only replaces its own requests (and it
// resends what it lost). On an unkeyed type (the doctor's echo) it is one history of 16.
inline TopicQos RpcRequestQos() {
  return TopicQos{.reliable = true,
                  .transient_local = false,
                  .history_depth = 16,
                  .max_samples = 16384,
                  .max_instances = 1024};
}

// How many requests a server handles from one client participant: a token bucket of
// `burst` requests that refills at `requests_per_s`. What is counted is the participant
// that wrote the request (its GUID prefix), not the client_id the request carries, which
// a client chooses itself; under the secure profile the participant is an authenticated
// identity. A request beyond the allowance is not handled: the first of each second per
// participant is answered by the server's `refuse` (a reply that says so), the others
// are dropped, and a client's resends of a request get through once it refills.
struct RpcLimits {
  double requests_per_s = 0;  // 0: unlimited. REQUIRES: >= 0. Default: 0
  double burst = 0;           // Default (0): twice requests_per_s, at least 1
};

template <typename ReqPS, typename RepPS>
class RpcServer {
 public:
  using Request = typename ReqPS::type;
  using Reply = typename RepPS::type;
  using Handler = std::function<Reply(const Request&)>;

  // `refuse` (optional) builds the reply to a request beyond `limits`.
  static Expected<std::unique_ptr<RpcServer>> Create(Participant& p, const std::string& service,
                                                     Handler handler, RpcLimits limits = {},
                                                     Handler refuse = nullptr) {
    if (!(limits.requests_per_s >= 0) || !(limits.burst >= 0))
      return Status::InvalidArgument("RpcLimits: requests_per_s and burst must be >= 0");
    std::unique_ptr<RpcServer> s(new RpcServer());
    s->limits_ = limits;
    if (s->limits_.burst == 0) s->limits_.burst = std::max(1.0, 2 * limits.requests_per_s);
    s->refuse_ = std::move(refuse);
    WLA3_ASSIGN_OR_RETURN(s->writer_, Writer<RepPS>::Create(p, service + "/reply", RpcQos()));
    auto* self = s.get();
    s->handler_ = std::move(handler);
    WLA3_ASSIGN_OR_RETURN(s->reader_,
                          Reader<ReqPS>::Create(p, service + "/request", RpcRequestQos()));
    s->serving_ = std::thread([self] { self->ServeUntilStopped(); });
    return s;
  }

  // Stops serving: the handler does not run once this returns.
  ~RpcServer() {
    stop_.store(true);
    if (serving_.joinable()) serving_.join();
  }

  // Replies the writer could not send (reported by the owner's health output).
  uint64_t failed_replies() const { return failed_replies_.load(); }
  // Resent requests answered from the cache (the handler did not run again).
  uint64_t repeated_requests() const { return repeated_requests_.load(); }
  // Requests beyond RpcLimits, refused or dropped (the handler did not run).
  uint64_t limited_requests() const { return limited_requests_.load(); }

  // How many recent replies are kept for resent requests. A client resends within its
  // deadline (seconds), so only the last few hundred requests can be resent.
  static constexpr size_t kReplyCache = 256;

 private:
  RpcServer() = default;

  struct Bucket {
    double tokens = 0;
    int64_t refilled_ns = 0;
    int64_t refused_ns = 0;  // when the last refusal was answered
  };
  // Buckets kept at once: a participant beyond them evicts the longest idle one.
  static constexpr size_t kMaxBuckets = 4096;

  // True when `participant` may be served now (and takes its token); false when it is
  // over its allowance, with *answer set when this refusal is the second's first.
  bool Admit(const std::string& participant, bool* answer) {
    const int64_t now = MonotonicNanos();
    auto it = buckets_.find(participant);
    if (it == buckets_.end()) {
      if (buckets_.size() >= kMaxBuckets) {
        auto idle = buckets_.begin();
        for (auto b = buckets_.begin(); b != buckets_.end(); ++b)
          if (b->second.refilled_ns < idle->second.refilled_ns) idle = b;
        buckets_.erase(idle);
      }
      it = buckets_.emplace(participant, Bucket{limits_.burst, now, 0}).first;
    }
    Bucket& b = it->second;
    b.tokens = std::min(limits_.burst,
                        b.tokens + limits_.requests_per_s * double(now - b.refilled_ns) * 1e-9);
    b.refilled_ns = now;
    if (b.tokens >= 1) {
      b.tokens -= 1;
      return true;
    }
    *answer = now - b.refused_ns >= 1000000000;
    if (*answer) b.refused_ns = now;
    return false;
  }

  // How long the serving thread waits for a request before it looks at stop_ again.
  static constexpr int64_t kStopPollMs = 100;

  void ServeUntilStopped() {
    Request req;
    SampleMeta meta;
    while (!stop_.load()) {
      if (reader_->TakeWait(&req, Deadline::InMillis(kStopPollMs), &meta)) Serve(req, meta);
    }
  }

  void Serve(const Request& req, const SampleMeta& meta) {
    const std::string key = req.client_id() + "\n" + req.request_id();
    Reply rep;
    auto cached = replies_.find(key);
    bool answer = false;
    if (cached != replies_.end()) {
      rep = cached->second;  // a resend costs no more than its reply
      repeated_requests_.fetch_add(1);
    } else if (limits_.requests_per_s > 0 && !Admit(meta.writer_guid.substr(0, 24), &answer)) {
      limited_requests_.fetch_add(1);
      if (!answer || !refuse_) return;
      rep = refuse_(req);  // not cached: a resend once refilled is handled
      rep.request_id(req.request_id());
      rep.client_id(req.client_id());
    } else {
      rep = handler_(req);
      rep.request_id(req.request_id());
      rep.client_id(req.client_id());
      replies_.emplace(key, rep);
      order_.push_back(key);
      if (order_.size() > kReplyCache) {
        replies_.erase(order_.front());
        order_.pop_front();
      }
    }
    Status st = writer_->Write(rep);
    if (!st.ok()) failed_replies_.fetch_add(1);
  }

  Handler handler_;
  Handler refuse_;
  RpcLimits limits_;
  // Touched only by Serve, on the serving thread.
  std::map<std::string, Bucket> buckets_;  // by client participant (GUID prefix)
  std::map<std::string, Reply> replies_;
  std::deque<std::string> order_;
  std::atomic<uint64_t> failed_replies_{0};
  std::atomic<uint64_t> repeated_requests_{0};
  std::atomic<uint64_t> limited_requests_{0};
  std::unique_ptr<Writer<RepPS>> writer_;
  std::unique_ptr<Reader<ReqPS>> reader_;
  std::atomic<bool> stop_{false};
  std::thread serving_;  // joined by the destructor before the endpoints go
};

template <typename ReqPS, typename RepPS>
class RpcClient {
 public:
  using Request = typename ReqPS::type;
  using Reply = typename RepPS::type;

  static Expected<std::unique_ptr<RpcClient>> Create(Participant& p, const std::string& service) {
    std::unique_ptr<RpcClient> c(new RpcClient());
    c->service_ = service;
    c->client_id_ = p.guid_prefix() + "/" + Hex64(Hash64(&c, sizeof(void*), MonotonicNanos()));
    WLA3_ASSIGN_OR_RETURN(c->writer_,
                          Writer<ReqPS>::Create(p, service + "/request", RpcRequestQos()));
    auto* self = c.get();
    WLA3_ASSIGN_OR_RETURN(
        c->reader_,
        Reader<RepPS>::Create(p, service + "/reply", RpcQos(),
                              [self](const Reply& rep, const SampleMeta&) { self->Deliver(rep); }));
    return c;
  }

  // Sends `request` (its request_id and client_id are overwritten) and waits for the
  // reply, resending it after 250 ms, then at doubling intervals up to 2 s, until the
  // deadline. Unavailable: no server matched before the deadline. Timeout: the server
  // matched but did not answer in time.
  Expected<Reply> Call(Request request, Deadline deadline) {
    if (!writer_->WaitForReaders(1, deadline) || !reader_->WaitForWriters(1, deadline)) {
      return Status::Unavailable("no server for '" + service_ + "' answered discovery");
    }
    const std::string id = client_id_ + "#" + std::to_string(next_id_.fetch_add(1));
    request.request_id(id);
    request.client_id(client_id_);
    {
      std::lock_guard<std::mutex> lock(mu_);
      waiting_[id] = nullptr;
    }
    bool answered = false;
    std::unique_lock<std::mutex> lock(mu_);
    for (int64_t interval_ms = 250; !answered && !deadline.Expired();
         interval_ms = std::min<int64_t>(2 * interval_ms, 2000)) {
      lock.unlock();
      Status st = writer_->Write(request);
      lock.lock();
      if (!st.ok()) {
        waiting_.erase(id);
        return st.WithContext("sending a request to '" + service_ + "'");
      }
      const auto retry_at = SteadyClock::now() + std::chrono::milliseconds(interval_ms);
      answered = cv_.wait_until(lock, std::min(retry_at, deadline.at()),
                                [&] { return waiting_[id] != nullptr; });
    }
    std::unique_ptr<Reply> reply = std::move(waiting_[id]);
    waiting_.erase(id);
    if (!answered) return Status::Timeout("'" + service_ + "' did not reply in time");
    return std::move(*reply);
  }

 private:
  RpcClient() = default;

  void Deliver(const Reply& rep) {
    if (rep.client_id() != client_id_) return;
    {
      std::lock_guard<std::mutex> lock(mu_);
      auto it = waiting_.find(rep.request_id());
      if (it == waiting_.end()) return;  // a reply that arrived after its Call gave up
      it->second = std::make_unique<Reply>(rep);
    }
    cv_.notify_all();
  }

  std::string service_;
  std::string client_id_;
  std::atomic<uint64_t> next_id_{1};
  std::mutex mu_;
  std::condition_variable cv_;
  std::map<std::string, std::unique_ptr<Reply>> waiting_;
  std::unique_ptr<Writer<ReqPS>> writer_;
  std::unique_ptr<Reader<RepPS>> reader_;  // declared last: destroyed first
};

}  // namespace wla3::dds
