// Floods of control requests at a real coordinator process on a private domain, while
// another client asks for the job list ten times and `wla3 status` runs once. Each of the
// other client's requests is answered within 1 s, `wla3 status` succeeds, and the
// coordinator says it refused the flooder's excess (--max-requests-per-s, dds::RpcLimits).
//
// Two flooders, each a process of its own (wla3_control_flooder), as another host's
// client would be:
//  - a wla3 client (dds::RpcClient) calling from 16 threads as fast as it is answered;
//  - a raw DDS writer of the request topic that never waits for a reply, at 10 000
//    requests per second.
// What neither covers: a raw writer faster than the coordinator's DDS receive thread can
// take samples (about 20 000 to 40 000 a second on the 2-core test host). Its samples
// fill the transport's queue before any wla3 code sees them, and other clients' requests
// are lost there too (docs/security.md "Not covered").
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <iostream>
#include <thread>
#include <vector>

#include "wla3/dds/participant.h"
#include "wla3/dds/rpc.h"
#include "wla3/idl/control_topics.h"
#include "wla3/testing/process_cluster.h"
#include "wla3_idl/controlPubSubTypes.h"

namespace wla3 {
namespace {

using testing::ProcessCluster;
namespace ctl = ::wla3::control;
using JobsClient = dds::RpcClient<ctl::ControlRequestPubSubType, ctl::ControlReplyPubSubType>;

std::unique_ptr<dds::Participant> Plain(int domain, const std::string& name) {
  dds::ParticipantOptions o = dds::ParticipantOptionsFromEnv();
  o.domain = domain;
  o.profile = "local";
  o.name = name;
  auto p = dds::Participant::Create(o);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? std::move(p).value() : nullptr;
}

ctl::ControlRequest ListRequest() {
  ctl::ControlRequest r;
  r.version(1);
  r.op("list");
  return r;
}

// Starts the flooder (wla3_control_flooder ARGS...), times another client's calls and
// one `wla3 status` while it runs, and checks that the flood ran at `min_per_s` requests
// a second or more over the time it ran (a count alone would depend on how fast the
// other client's calls were) and that the coordinator refused its excess.
void CheckOtherClientsUnderFlood(const std::vector<std::string>& flood_args, double min_per_s) {
  ProcessCluster c(ProcessCluster::WithWorkers(0));
  ASSERT_TRUE(c.StartCoordinator().ok()) << c.Logs();
  std::vector<std::string> args = {std::to_string(c.domain())};
  args.insert(args.end(), flood_args.begin(), flood_args.end());
  testing::ProcessOptions po = testing::Command(testing::BinPath("wla3_control_flooder"), args);
  po.env = c.Env();
  po.output_path = c.dir() + "/flooder.log";
  auto flooder = testing::ChildProcess::Spawn(po);
  ASSERT_TRUE(flooder.ok()) << flooder.status().ToString();
  ASSERT_TRUE((*flooder)->WaitForOutput("flooding", Deadline::InMillis(15000)))
      << "the flooder did not start\n"
      << (*flooder)->Output() << c.Logs();
  const auto flood_start = std::chrono::steady_clock::now();

  auto other = Plain(c.domain(), "other");
  ASSERT_TRUE(other);
  auto client = JobsClient::Create(*other, idl::kJobsService);
  ASSERT_TRUE(client.ok()) << client.status().ToString();
  auto first = (*client)->Call(ListRequest(), Deadline::InMillis(10000));  // discovery
  ASSERT_TRUE(first.ok()) << first.status().ToString() << "\n" << c.Logs();
  std::vector<int64_t> waits_ms;
  for (int i = 0; i < 10; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    auto reply = (*client)->Call(ListRequest(), Deadline::InMillis(5000));
    waits_ms.push_back(
        std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0)
            .count());
    ASSERT_TRUE(reply.ok()) << reply.status().ToString() << "\n" << c.Logs();
    EXPECT_EQ(reply->code(), "ok") << reply->message();
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  const testing::RunResult status = c.Cli({"status"}, 30000);
  EXPECT_EQ(status.exit_code, 0) << status.output;

  ASSERT_TRUE((*flooder)->Running()) << (*flooder)->Output();
  (*flooder)->Kill9();
  const double flood_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - flood_start).count();
  const std::string out = (*flooder)->Output();
  const size_t last = out.rfind("sent ");
  const int64_t sent = last == std::string::npos ? 0 : std::atoll(out.c_str() + last + 5);
  const int64_t worst = *std::max_element(waits_ms.begin(), waits_ms.end());
  EXPECT_LT(worst, 1000) << "another client's request waited " << worst << " ms";
  EXPECT_GE(static_cast<double>(sent), min_per_s * flood_s)
      << "the flood was not a flood: " << sent << " requests in " << flood_s << " s";
  EXPECT_TRUE(c.coordinator()->WaitForOutput("requests per second; refusing the excess",
                                             Deadline::InMillis(2000)))
      << c.Logs();
  std::cout << "flood: " << sent << " requests or more in " << flood_s
            << " s while the other client asked 10 times;"
            << " its slowest answer took " << worst << " ms; `wla3 status` took " << status.seconds
            << " s\n";
}

// WLA3_FLOOD_RATE raises the rate, to find where a host's receive thread falls behind.
TEST(ControlFlood, ARawWriterAt10000RequestsPerSecondDoesNotDelayAnotherClient) {
  const char* rate = std::getenv("WLA3_FLOOD_RATE");
  // Half the rate asked for: the flooder paces itself and may lag.
  CheckOtherClientsUnderFlood({"raw", rate != nullptr ? rate : "10000"},
                              0.5 * (rate != nullptr ? std::atof(rate) : 10000));
}

TEST(ControlFlood, AClientCallingFrom16ThreadsAsFastAsItCanDoesNotDelayAnotherClient) {
  CheckOtherClientsUnderFlood({"client", "16"}, 100);
}

}  // namespace
}  // namespace wla3
