// Request/reply over two topics, "<service>/request" and "<service>/reply".
//
// ReqPS and RepPS are fastddsgen PubSubTypes whose sample types both have string
// fields `request_id` and `client_id`. A client stamps both on every request; the
// server copies them into the reply; each client keeps only replies addressed to it.
//
//   RpcClient<JobRequestPubSubType, JobReplyPubSubType> client(...);
//   Expected<JobReply> reply = client.Call(request, Deadline::InMillis(3000));
//
// Thread-safety: Call() may be used from several threads at once. The server's handler
// runs on the DDS listener thread, one request at a time, and must not block for long.
#pragma once

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>

#include "wla3/common/clock.h"
#include "wla3/common/hash.h"
#include "wla3/common/status.h"
#include "wla3/dds/endpoint.h"

namespace wla3::dds {

// Requests and replies are reliable and volatile; depth bounds what a burst may queue.
inline TopicQos RpcQos() {
  return TopicQos{.reliable = true, .transient_local = false, .history_depth = 64};
}

template <typename ReqPS, typename RepPS>
class RpcServer {
 public:
  using Request = typename ReqPS::type;
  using Reply = typename RepPS::type;
  using Handler = std::function<Reply(const Request&)>;

  static Expected<std::unique_ptr<RpcServer>> Create(Participant& p, const std::string& service,
                                                     Handler handler) {
    std::unique_ptr<RpcServer> s(new RpcServer());
    WLA3_ASSIGN_OR_RETURN(s->writer_, Writer<RepPS>::Create(p, service + "/reply", RpcQos()));
    auto* self = s.get();
    WLA3_ASSIGN_OR_RETURN(
        s->reader_, Reader<ReqPS>::Create(p, service + "/request", RpcQos(),
                                          [self, handler = std::move(handler)](const Request& req,
                                                                               const SampleMeta&) {
                                            Reply rep = handler(req);
                                            rep.request_id(req.request_id());
                                            rep.client_id(req.client_id());
                                            Status st = self->writer_->Write(rep);
                                            if (!st.ok()) self->failed_replies_.fetch_add(1);
                                          }));
    return s;
  }

  // Replies the writer could not send (reported by the owner's health output).
  uint64_t failed_replies() const { return failed_replies_.load(); }

 private:
  RpcServer() = default;
  std::unique_ptr<Writer<RepPS>> writer_;
  std::unique_ptr<Reader<ReqPS>> reader_;  // declared last: destroyed first
  std::atomic<uint64_t> failed_replies_{0};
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
    WLA3_ASSIGN_OR_RETURN(c->writer_, Writer<ReqPS>::Create(p, service + "/request", RpcQos()));
    auto* self = c.get();
    WLA3_ASSIGN_OR_RETURN(
        c->reader_,
        Reader<RepPS>::Create(p, service + "/reply", RpcQos(),
                              [self](const Reply& rep, const SampleMeta&) { self->Deliver(rep); }));
    return c;
  }

  // Sends `request` (its request_id and client_id are overwritten) and waits for the
  // reply. Unavailable: no server matched before the deadline. Timeout: the server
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
    Status st = writer_->Write(request);
    std::unique_lock<std::mutex> lock(mu_);
    if (!st.ok()) {
      waiting_.erase(id);
      return st.WithContext("sending a request to '" + service_ + "'");
    }
    bool answered = cv_.wait_until(lock, deadline.at(), [&] { return waiting_[id] != nullptr; });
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
