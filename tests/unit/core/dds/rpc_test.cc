#include "wla3/dds/rpc.h"

#include <gtest/gtest.h>

#include <atomic>
#include <map>
#include <mutex>
#include <thread>

#include "test_domain.h"
#include "wla3_idl/dds_test_types.h"
#include "wla3_idl/dds_test_typesPubSubTypes.h"

namespace wla3::dds {
namespace {

using EchoPS = wla3_test::EchoPubSubType;
using Client = RpcClient<EchoPS, EchoPS>;
using Server = RpcServer<EchoPS, EchoPS>;

std::unique_ptr<Participant> MakeParticipant() {
  ParticipantOptions o;
  o.domain = testing::UniqueDomain();
  auto p = Participant::Create(o);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return std::move(p).value();
}

TEST(Rpc, ConcurrentCallsEachGetTheirOwnReply) {
  auto sp = MakeParticipant();
  auto cp = MakeParticipant();
  auto server = Server::Create(*sp, "test/rpc", [](const wla3_test::Echo& req) {
    wla3_test::Echo rep;
    rep.value(req.value() * 10);
    rep.text("for " + req.text());
    return rep;
  });
  ASSERT_TRUE(server.ok());
  auto client = Client::Create(*cp, "test/rpc");
  ASSERT_TRUE(client.ok());
  std::vector<std::thread> threads;
  std::vector<int> results(8, -1);
  for (int i = 0; i < 8; ++i) {
    threads.emplace_back([&, i] {
      wla3_test::Echo req;
      req.value(i);
      req.text(std::to_string(i));
      auto rep = (*client)->Call(req, Deadline::InMillis(8000));
      if (rep.ok() && rep->text() == "for " + std::to_string(i)) results[i] = rep->value();
    });
  }
  for (auto& t : threads) t.join();
  for (int i = 0; i < 8; ++i) EXPECT_EQ(results[i], i * 10) << "call " << i;
}

// The handler runs on the server's own thread: while it is slow, the participant's DDS
// receive thread goes on delivering other topics' samples (a coordinator's slow submit
// must not delay its workers' reports).
TEST(Rpc, ASlowHandlerDoesNotDelayOtherReadersOfTheServersParticipant) {
  auto sp = MakeParticipant();
  auto cp = MakeParticipant();
  std::atomic<bool> in_handler{false};
  auto server = Server::Create(*sp, "test/slow", [&](const wla3_test::Echo& req) {
    in_handler.store(true);
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    return req;
  });
  ASSERT_TRUE(server.ok());
  std::atomic<int64_t> delivered_ns{0};
  auto others = Reader<EchoPS>::Create(
      *sp, "test/slow-other", RpcQos(),
      [&](const wla3_test::Echo&, const SampleMeta&) { delivered_ns.store(MonotonicNanos()); });
  ASSERT_TRUE(others.ok());
  auto other_w = Writer<EchoPS>::Create(*cp, "test/slow-other", RpcQos());
  ASSERT_TRUE(other_w.ok());
  ASSERT_TRUE((*other_w)->WaitForReaders(1, Deadline::InMillis(5000)));
  auto client = Client::Create(*cp, "test/slow");
  ASSERT_TRUE(client.ok());
  std::thread call([&] { (void)(*client)->Call(wla3_test::Echo(), Deadline::InMillis(8000)); });
  const Deadline d = Deadline::InMillis(5000);
  while (!in_handler.load() && !d.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(in_handler.load());
  const int64_t sent_ns = MonotonicNanos();
  ASSERT_TRUE((*other_w)->Write(wla3_test::Echo()).ok());
  const Deadline got = Deadline::InMillis(1000);
  while (delivered_ns.load() == 0 && !got.Expired())
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  call.join();
  ASSERT_NE(delivered_ns.load(), 0) << "the other topic's sample never arrived";
  EXPECT_LT(delivered_ns.load() - sent_ns, 500'000'000)
      << "the other topic's sample waited for the handler";
}

// A server that loses the first copy of every request, as a request sent before the
// real server's reader has matched is lost: the client's resend gets the answer.
TEST(Rpc, AClientResendsARequestThatWasLost) {
  auto sp = MakeParticipant();
  auto cp = MakeParticipant();
  auto replies = Writer<EchoPS>::Create(*sp, "test/lossy/reply", RpcQos());
  ASSERT_TRUE(replies.ok());
  std::mutex mu;
  std::map<std::string, int> copies;
  auto requests = Reader<EchoPS>::Create(
      *sp, "test/lossy/request", RpcQos(), [&](const wla3_test::Echo& req, const SampleMeta&) {
        int seen;
        {
          std::lock_guard<std::mutex> lock(mu);
          seen = ++copies[req.request_id()];
        }
        if (seen == 1) return;  // lost
        wla3_test::Echo rep = req;
        rep.value(req.value() + 1);
        EXPECT_TRUE((*replies)->Write(rep).ok());
      });
  ASSERT_TRUE(requests.ok());
  auto client = Client::Create(*cp, "test/lossy");
  ASSERT_TRUE(client.ok());
  wla3_test::Echo req;
  req.value(41);
  auto rep = (*client)->Call(req, Deadline::InMillis(8000));
  ASSERT_TRUE(rep.ok()) << rep.status().ToString();
  EXPECT_EQ(rep->value(), 42);
  std::lock_guard<std::mutex> lock(mu);
  ASSERT_EQ(copies.size(), 1u);
  EXPECT_GE(copies.begin()->second, 2);
}

// A resent request (same request_id) is answered again from the server's cache: the
// handler runs once, so a retried submit cannot submit twice.
TEST(Rpc, AServerRunsTheHandlerOncePerRequestIdAndAnswersEveryCopy) {
  auto sp = MakeParticipant();
  auto cp = MakeParticipant();
  std::atomic<int> handled{0};
  auto server = Server::Create(*sp, "test/once", [&](const wla3_test::Echo& req) {
    handled.fetch_add(1);
    wla3_test::Echo rep;
    rep.value(req.value() * 2);
    return rep;
  });
  ASSERT_TRUE(server.ok());
  auto requests = Writer<EchoPS>::Create(*cp, "test/once/request", RpcQos());
  ASSERT_TRUE(requests.ok());
  std::atomic<int> answers{0};
  auto replies = Reader<EchoPS>::Create(*cp, "test/once/reply", RpcQos(),
                                        [&](const wla3_test::Echo& rep, const SampleMeta&) {
                                          if (rep.request_id() == "r1" && rep.value() == 14)
                                            answers.fetch_add(1);
                                        });
  ASSERT_TRUE(replies.ok());
  ASSERT_TRUE((*requests)->WaitForReaders(1, Deadline::InMillis(5000)));
  ASSERT_TRUE((*replies)->WaitForWriters(1, Deadline::InMillis(5000)));
  wla3_test::Echo req;
  req.request_id("r1");
  req.client_id("c1");
  req.value(7);
  // Copies until three are answered: a copy written before the server's reply writer has
  // matched this reader may go unanswered (rpc.h "Delivery"), as a real client resends.
  const Deadline d = Deadline::InMillis(10000);
  for (int sent = 0; answers.load() < 3 && !d.Expired(); ++sent) {
    if (sent < 3 || sent % 20 == 0) {
      ASSERT_TRUE((*requests)->Write(req).ok());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_GE(answers.load(), 3);
  EXPECT_EQ(handled.load(), 1);
  EXPECT_GE((*server)->repeated_requests(), 2u);
}

// A client over its allowance is refused (the first time in a second) and then dropped,
// without the handler running, while another client participant is served at once; the
// first client's resends get through once its allowance refills.
TEST(Rpc, AClientBeyondItsRateIsRefusedAndOthersAreServed) {
  auto sp = MakeParticipant();
  auto flooder_p = MakeParticipant();
  auto other_p = MakeParticipant();
  std::atomic<int> handled{0};
  auto server = Server::Create(
      *sp, "test/limited",
      [&](const wla3_test::Echo& req) {
        handled.fetch_add(1);
        wla3_test::Echo rep;
        rep.value(req.value() * 10);
        rep.text("handled");
        return rep;
      },
      RpcLimits{.requests_per_s = 2, .burst = 3},
      [](const wla3_test::Echo&) {
        wla3_test::Echo rep;
        rep.text("refused");
        return rep;
      });
  ASSERT_TRUE(server.ok()) << server.status().ToString();
  auto flooder = Client::Create(*flooder_p, "test/limited");
  auto other = Client::Create(*other_p, "test/limited");
  ASSERT_TRUE(flooder.ok() && other.ok());
  wla3_test::Echo req;
  req.value(1);
  for (int i = 0; i < 3; ++i) {  // the burst
    auto rep = (*flooder)->Call(req, Deadline::InMillis(5000));
    ASSERT_TRUE(rep.ok()) << rep.status().ToString();
    EXPECT_EQ(rep->text(), "handled") << "call " << i;
  }
  auto refused = (*flooder)->Call(req, Deadline::InMillis(5000));
  ASSERT_TRUE(refused.ok()) << refused.status().ToString();
  EXPECT_EQ(refused->text(), "refused");
  EXPECT_EQ(handled.load(), 3);
  // At once again: dropped, not refused twice in a second; a resend gets through once
  // the allowance refills (2/s).
  auto later = (*flooder)->Call(req, Deadline::InMillis(5000));
  ASSERT_TRUE(later.ok()) << later.status().ToString();
  EXPECT_EQ(later->text(), "handled");
  EXPECT_GE((*server)->limited_requests(), 2u);
  // The other participant has an allowance of its own.
  auto served = (*other)->Call(req, Deadline::InMillis(2000));
  ASSERT_TRUE(served.ok()) << served.status().ToString();
  EXPECT_EQ(served->text(), "handled");
  EXPECT_FALSE(Server::Create(*sp, "test/bad", nullptr, RpcLimits{.requests_per_s = -1}).ok());
}

TEST(Rpc, NoServerIsUnavailableWithinTheDeadline) {
  auto cp = MakeParticipant();
  auto client = Client::Create(*cp, "test/nobody");
  ASSERT_TRUE(client.ok());
  const auto start = SteadyClock::now();
  auto rep = (*client)->Call(wla3_test::Echo(), Deadline::InMillis(700));
  const auto waited = SteadyClock::now() - start;
  ASSERT_FALSE(rep.ok());
  EXPECT_EQ(rep.status().code(), Code::kUnavailable);
  EXPECT_LT(waited, std::chrono::seconds(3));
}

}  // namespace
}  // namespace wla3::dds
