// wla3_control_flooder DOMAIN raw RATE | DOMAIN client THREADS
//
// Floods the coordinator's request topic on DOMAIN (profile local) until killed:
//   raw RATE        a raw DDS writer that never waits for a reply, RATE requests a second;
//   client THREADS  a wla3 client (dds::RpcClient) calling from THREADS threads, each as
//                   soon as its last call returned.
// Prints "flooding" once the coordinator matched, then "sent N" every 100 requests.
// Exit: 2 usage, 3 no coordinator within 10 s.
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "wla3/dds/endpoint.h"
#include "wla3/dds/participant.h"
#include "wla3/dds/rpc.h"
#include "wla3/idl/control_topics.h"
#include "wla3_idl/controlPubSubTypes.h"

namespace wla3 {
namespace {

namespace ctl = ::wla3::control;
using JobsClient = dds::RpcClient<ctl::ControlRequestPubSubType, ctl::ControlReplyPubSubType>;

ctl::ControlRequest ListRequest() {
  ctl::ControlRequest r;
  r.version(1);
  r.op("list");
  return r;
}

void Sent(uint64_t n) {
  if (n % 100 == 0) std::printf("sent %llu\n", static_cast<unsigned long long>(n));
  if (n % 100 == 0) std::fflush(stdout);
}

int RawFlood(dds::Participant& p, double rate) {
  auto requests = dds::Writer<ctl::ControlRequestPubSubType>::Create(
      p, std::string(idl::kJobsService) + "/request", dds::RpcRequestQos());
  if (!requests.ok() || !(*requests)->WaitForReaders(1, Deadline::InMillis(10000))) return 3;
  ctl::ControlRequest r = ListRequest();
  r.client_id("flooder");
  std::printf("flooding\n");
  const auto t0 = std::chrono::steady_clock::now();
  for (uint64_t i = 1;; ++i) {
    r.request_id("flood#" + std::to_string(i));
    (void)(*requests)->Write(r);
    Sent(i);
    std::this_thread::sleep_until(t0 + std::chrono::nanoseconds(int64_t(1e9 * double(i) / rate)));
  }
}

int ClientFlood(dds::Participant& p, int threads) {
  auto client = JobsClient::Create(p, idl::kJobsService);
  if (!client.ok() || !(*client)->Call(ListRequest(), Deadline::InMillis(10000)).ok()) return 3;
  std::printf("flooding\n");
  std::fflush(stdout);
  std::atomic<uint64_t> sent{0};
  std::vector<std::thread> callers;
  for (int t = 0; t < threads; ++t) {
    callers.emplace_back([&] {
      for (;;) {
        (void)(*client)->Call(ListRequest(), Deadline::InMillis(2000));
        Sent(sent.fetch_add(1) + 1);
      }
    });
  }
  for (auto& t : callers) t.join();
  return 0;
}

int Main(int argc, char** argv) {
  const std::string mode = argc == 4 ? argv[2] : "";
  const double n = argc == 4 ? std::atof(argv[3]) : 0;
  if ((mode != "raw" && mode != "client") || !(n > 0)) {
    std::fprintf(stderr, "usage: wla3_control_flooder DOMAIN raw RATE | DOMAIN client THREADS\n");
    return 2;
  }
  dds::ParticipantOptions o = dds::ParticipantOptionsFromEnv();
  o.domain = std::atoi(argv[1]);
  o.profile = "local";
  o.name = "flooder";
  auto p = dds::Participant::Create(o);
  if (!p.ok()) {
    std::fprintf(stderr, "%s\n", p.status().ToString().c_str());
    return 3;
  }
  return mode == "raw" ? RawFlood(**p, n) : ClientFlood(**p, int(n));
}

}  // namespace
}  // namespace wla3

int main(int argc, char** argv) { return wla3::Main(argc, argv); }
