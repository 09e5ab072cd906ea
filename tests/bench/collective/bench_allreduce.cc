// wla3 allreduce benchmark: one process per rank over the Fast DDS transport.
//
//   wla3_bench_allreduce --rank R --world N --domain D [--mode shm|dds|net]
//       [--interfaces 10.231.0.1] [--sizes 4096,65536,...] [--seconds 0.5]
//       [--security-dir PKI --identity worker-N]   (DDS Security, docs/security.md)
//
// Every rank runs the same schedule; rank 0 prints one line per size:
//   size_bytes=4096 iters=2000 time_us=41.2 algbw_GBps=0.099 busbw_GBps=0.099
// time_us is the median per-iteration time on rank 0; busbw = algbw * 2(n-1)/n
// (nccl-tests). The buffer is allocated and touched once, before timing.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "wla3/collective/allreduce.h"
#include "wla3/collective/transport/dds.h"
#include "wla3/collective/transport/shm.h"
#include "wla3/common/clock.h"

using namespace wla3;
using namespace wla3::collective;

namespace {

std::vector<size_t> ParseSizes(const std::string& s) {
  std::vector<size_t> out;
  size_t pos = 0;
  while (pos < s.size()) {
    size_t next = s.find(',', pos);
    if (next == std::string::npos) next = s.size();
    out.push_back(std::stoull(s.substr(pos, next - pos)));
    pos = next + 1;
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  int rank = 0, world = 2, domain = 0;
  std::string mode = "shm", sizes_arg = "4096,65536,1048576,4194304,16777216,67108864";
  std::string algo = "auto";
  double seconds = 0.5;
  size_t chunk_floats = 0;  // 0: the transport's default
  int depth = 0, window = 4;
  std::vector<std::string> interfaces;
  std::string security_dir, identity;  // DDS Security (the secure profile's bundle)
  for (int i = 1; i + 1 < argc; i += 2) {
    std::string k = argv[i], v = argv[i + 1];
    if (k == "--rank")
      rank = std::stoi(v);
    else if (k == "--world")
      world = std::stoi(v);
    else if (k == "--domain")
      domain = std::stoi(v);
    else if (k == "--mode")
      mode = v;
    else if (k == "--sizes")
      sizes_arg = v;
    else if (k == "--seconds")
      seconds = std::stod(v);
    else if (k == "--algorithm")
      algo = v;
    else if (k == "--interfaces")
      interfaces.push_back(v);
    else if (k == "--security-dir")
      security_dir = v;
    else if (k == "--identity")
      identity = v;
    else if (k == "--chunk-floats")
      chunk_floats = std::stoull(v);
    else if (k == "--depth")
      depth = std::stoi(v);
    else if (k == "--window")
      window = std::stoi(v);
    else {
      std::fprintf(stderr, "unknown flag %s\n", k.c_str());
      return 2;
    }
  }
  DdsTransportOptions to;
  to.domain = domain;
  to.job = 0xbe7c;
  to.member = static_cast<uint16_t>(rank);
  // shm: POSIX shared-memory rings (presence over DDS); dds: Fast DDS data-sharing;
  // net: Fast DDS over UDP (hosts or network namespaces).
  to.mode = mode == "net" ? DdsMode::kNetwork : DdsMode::kSharedMemory;
  to.interfaces = interfaces;
  to.security_dir = security_dir;
  to.identity = identity;
  ShmTransportOptions so;
  so.dds = to;
  if (chunk_floats) so.chunk_floats = to.chunk_floats = chunk_floats;
  if (depth) so.depth = to.depth = depth;
  auto transport = mode == "shm" ? CreateShmTransport(so) : CreateDdsTransport(to);
  if (!transport.ok()) {
    std::fprintf(stderr, "rank %d: %s\n", rank, transport.status().ToString().c_str());
    return 1;
  }
  CommunicatorOptions co;
  co.timeout_ms = 30000;
  co.window = window;
  Communicator comm(transport->get(), co);
  std::vector<uint16_t> members;
  for (int r = 0; r < world; ++r) members.push_back(static_cast<uint16_t>(r));
  Status s = comm.SetGeneration(1, members, Deadline::InMillis(20000));
  if (!s.ok()) {
    std::fprintf(stderr, "rank %d: %s\n", rank, s.ToString().c_str());
    return 1;
  }
  AllreduceOptions ao;
  ao.algorithm = algo == "ring"      ? AllreduceAlgorithm::kRing
                 : algo == "publish" ? AllreduceAlgorithm::kPublishAll
                                     : AllreduceAlgorithm::kAuto;
  Allreduce allreduce(&comm, ao);
  const std::vector<size_t> sizes = ParseSizes(sizes_arg);
  const size_t max_bytes = *std::max_element(sizes.begin(), sizes.end());
  std::vector<float> buf(max_bytes / sizeof(float), 1.0f);  // touched here, once
  uint64_t step = 0;
  std::vector<double> times;
  times.reserve(100000);
  for (size_t bytes : sizes) {
    const size_t n = bytes / sizeof(float);
    // Warm-up, then time for about `seconds`; the iteration count is rank 0's choice,
    // agreed on by an allreduce so that every rank runs the same schedule.
    for (int i = 0; i < 2; ++i) {
      if (!(s = allreduce.Run(buf.data(), n, step++)).ok()) break;
    }
    const int64_t t0 = MonotonicNanos();
    for (int i = 0; i < 3 && s.ok(); ++i) s = allreduce.Run(buf.data(), n, step++);
    const double per = (MonotonicNanos() - t0) / 3e9;
    float iters_f = rank == 0 ? static_cast<float>(std::clamp(seconds / per, 3.0, 20000.0)) : 0.0f;
    if (s.ok()) s = allreduce.Run(&iters_f, 1, step++);
    if (!s.ok()) {
      std::fprintf(stderr, "rank %d: size %zu: %s\n", rank, bytes, s.ToString().c_str());
      return 1;
    }
    const int iters = static_cast<int>(iters_f);
    times.clear();
    for (int i = 0; i < iters; ++i) {
      std::fill_n(buf.data(), std::min<size_t>(n, 1), 1.0f);
      const int64_t a = MonotonicNanos();
      s = allreduce.Run(buf.data(), n, step++);
      times.push_back((MonotonicNanos() - a) / 1e3);
      if (!s.ok()) {
        std::fprintf(stderr, "rank %d: size %zu: %s\n", rank, bytes, s.ToString().c_str());
        return 1;
      }
    }
    std::sort(times.begin(), times.end());
    const double median_us = times[times.size() / 2];
    const double algbw = bytes / (median_us * 1e-6) / 1e9;
    const double busbw = algbw * 2.0 * (world - 1) / world;
    if (rank == 0) {
      std::printf("size_bytes=%zu iters=%d time_us=%.2f algbw_GBps=%.4f busbw_GBps=%.4f\n", bytes,
                  iters, median_us, algbw, busbw);
      std::fflush(stdout);
    }
  }
  const TransportStats st = (*transport)->stats();
  if (st.overwritten != 0) {
    std::fprintf(stderr, "rank %d: %llu shared-memory chunks overwritten while in use\n", rank,
                 static_cast<unsigned long long>(st.overwritten));
    return 1;
  }
  return 0;
}
