// Observation -> chunk round trip against a running wla3-policy: publishes one G1
// observation (three 64x64 rgb8 cameras + depth, like wla3-g1sim run), waits for the chunk
// naming it, and repeats. Prints the percentiles of the round trip and of the service's
// own inference time (from rt/wla3/chunk_timing), then one key=value line.
//
//   wla3_bench_policy --domain 150 --count 200 --warmup 20
#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <thread>

#include "wla3/dds/endpoint.h"
#include "wla3_idl/policyPubSubTypes.h"
#include "wla3_idl/robotPubSubTypes.h"

using wla3::Deadline;
namespace msg = wla3_msgs::msg;

namespace {

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size())));
  return v[k];
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"wla3_bench_policy: observation -> chunk latency against wla3-policy"};
  int domain = 0, count = 200, warmup = 20, size = 64;
  std::string label = "policy";
  app.add_option("--domain", domain);
  app.add_option("--count", count);
  app.add_option("--warmup", warmup);
  app.add_option("--size", size, "camera width and height, px");
  app.add_option("--label", label, "prefix of the summary keys");
  CLI11_PARSE(app, argc, argv);

  wla3::dds::ParticipantOptions po = wla3::dds::ParticipantOptionsFromEnv();
  po.domain = domain;
  po.name = "wla3-bench-policy";
  auto participant = wla3::dds::Participant::Create(po);
  if (!participant.ok()) {
    std::cerr << participant.status().ToString() << "\n";
    return 2;
  }
  std::mutex mu;
  std::condition_variable cv;
  uint64_t answered = 0;
  int rejected = 0;
  std::vector<double> infer_ms;
  auto chunks = wla3::dds::Reader<msg::ActionChunkPubSubType>::Create(
      **participant, "rt/wla3/action_chunks", {.reliable = true, .history_depth = 8},
      [&](const msg::ActionChunk& c, const wla3::dds::SampleMeta&) {
        {
          std::lock_guard<std::mutex> l(mu);
          answered = std::max(answered, c.obs_seq());
        }
        cv.notify_all();
      });
  auto timing = wla3::dds::Reader<msg::ChunkTimingPubSubType>::Create(
      **participant, "rt/wla3/chunk_timing", {.reliable = false, .history_depth = 8},
      [&](const msg::ChunkTiming& t, const wla3::dds::SampleMeta&) {
        {
          std::lock_guard<std::mutex> l(mu);
          if (!t.rejected()) {
            infer_ms.push_back(t.infer_ms());
          } else {
            // A rejected chunk is an answer too (never published): stop waiting for it.
            ++rejected;
            answered = std::max(answered, t.obs_seq());
          }
        }
        cv.notify_all();
      });
  auto writer = wla3::dds::Writer<msg::ObservationPubSubType>::Create(
      **participant, "rt/wla3/observations", {.reliable = false, .history_depth = 1});
  if (!chunks.ok() || !timing.ok() || !writer.ok()) {
    std::cerr << "cannot create the DDS endpoints\n";
    return 2;
  }
  if (!(*writer)->WaitForReaders(1, Deadline::InMillis(20000)) ||
      !(*chunks)->WaitForWriters(1, Deadline::InMillis(20000))) {
    std::cerr << "no policy service on domain " << domain << "\n";
    return 3;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));

  msg::Observation obs;
  obs.version(1);
  obs.robot_id("bench");
  obs.episode_id(1);
  obs.embodiment("agibot_g1");
  obs.instruction("put the eraser on the shelf");
  for (const char* cam : {"head", "hand_left", "hand_right"}) {
    msg::Image im;
    im.camera(cam);
    im.height(static_cast<uint32_t>(size));
    im.width(static_cast<uint32_t>(size));
    im.encoding("rgb8");
    std::vector<uint8_t> px(static_cast<size_t>(size) * size * 3);
    for (size_t i = 0; i < px.size(); ++i) px[i] = static_cast<uint8_t>((i * 37) & 0xff);
    im.data(px);
    obs.images().push_back(im);
    im.encoding("16UC1");
    im.data(std::vector<uint8_t>(static_cast<size_t>(size) * size * 2, 7));
    obs.images().push_back(im);
  }
  obs.state({-0.45f, 0.12f, 0.0f, -1.9f, 0.0f, 2.35f, 0.0f, -0.45f, -0.12f, -0.0f, -1.9f, -0.0f,
             2.35f, -0.0f, 0.08f, 0.08f});

  std::vector<double> rtt;
  int lost = 0;
  for (int i = 0; i < warmup + count; ++i) {
    const uint64_t seq = static_cast<uint64_t>(i) + 1;
    obs.seq(seq);
    obs.step(static_cast<uint32_t>(i % 400));
    int rejected_before;
    {
      std::lock_guard<std::mutex> l(mu);
      rejected_before = rejected;
    }
    const auto t0 = std::chrono::steady_clock::now();
    if (!(*writer)->Write(obs).ok()) return 4;
    std::unique_lock<std::mutex> l(mu);
    // Observations are best effort: one lost on the way is counted and re-measured.
    if (!cv.wait_for(l, std::chrono::seconds(2), [&] { return answered >= seq; })) {
      ++lost;
      continue;
    }
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (i >= warmup && rejected == rejected_before) rtt.push_back(ms);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::vector<double> inf;
  {
    std::lock_guard<std::mutex> l(mu);
    inf.assign(infer_ms.begin() + std::min<size_t>(infer_ms.size(), warmup), infer_ms.end());
  }
  std::printf("%s: %zu round trips (after %d warm-up), %d unanswered, %d chunks rejected\n",
              label.c_str(), rtt.size(), warmup, lost, rejected);
  std::printf("%s: round trip p50 %.3f ms  p99 %.3f ms  max %.3f ms\n", label.c_str(),
              Percentile(rtt, 0.5), Percentile(rtt, 0.99), Percentile(rtt, 1.0));
  std::printf("%s: service inference p50 %.3f ms  p99 %.3f ms\n", label.c_str(),
              Percentile(inf, 0.5), Percentile(inf, 0.99));
  std::printf("%s_p50_ms=%.3f %s_p99_ms=%.3f %s_infer_p50_ms=%.3f\n", label.c_str(),
              Percentile(rtt, 0.5), label.c_str(), Percentile(rtt, 0.99), label.c_str(),
              Percentile(inf, 0.5));
  return rtt.empty() ? 5 : 0;
}
