#include "wla3/dds/rpc.h"

#include <gtest/gtest.h>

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
