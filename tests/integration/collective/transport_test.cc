// Allreduce, reduce and broadcast across real processes, over each transport.
#include <gtest/gtest.h>

#include <ostream>

#include "process_util.h"

namespace wla3::testing {
namespace {

struct TransportCase {
  const char* mode;
  int world;
};

class CollectiveProcesses : public ::testing::TestWithParam<TransportCase> {};

TEST_P(CollectiveProcesses, EveryCollectiveIsRightOnEveryRank) {
  const TransportCase c = GetParam();
  const std::string name = std::string("coll-") + c.mode + std::to_string(c.world);
  const int domain = TestDomain(name);
  const std::string dir = TempDir(name);
  Processes procs;
  std::vector<pid_t> pids;
  for (int r = 0; r < c.world; ++r) {
    pids.push_back(
        procs.Start({BinDir() + "/wla3_collective_node", "--rank", std::to_string(r), "--world",
                     std::to_string(c.world), "--domain", std::to_string(domain), "--mode", c.mode},
                    dir + "/rank" + std::to_string(r) + ".log"));
    ASSERT_GT(pids.back(), 0);
  }
  std::vector<std::string> hashes;
  for (int r = 0; r < c.world; ++r) {
    const int rc = procs.Wait(pids[r], std::chrono::seconds(90));
    const std::string log = ReadAll(dir + "/rank" + std::to_string(r) + ".log");
    EXPECT_EQ(0, rc) << "rank " << r << " log:\n" << log;
    // Results identical on every rank: compare the allreduce and broadcast hashes.
    std::string h;
    for (const auto& kv : Lines(log, "ok allreduce")) h += kv.at("hash") + ",";
    for (const auto& kv : Lines(log, "ok broadcast")) h += kv.at("hash") + ",";
    EXPECT_EQ(5u * 3u, Lines(log, "ok allreduce").size() + Lines(log, "ok broadcast").size())
        << log;
    hashes.push_back(h);
  }
  for (int r = 1; r < c.world; ++r) EXPECT_EQ(hashes[0], hashes[r]) << "rank " << r;
}

INSTANTIATE_TEST_SUITE_P(Modes, CollectiveProcesses,
                         ::testing::Values(TransportCase{"shm", 2}, TransportCase{"shm", 3},
                                           TransportCase{"dds", 3}, TransportCase{"net", 2}),
                         [](const auto& info) {
                           return std::string(info.param.mode) + std::to_string(info.param.world);
                         });

// A receiver may hold a chunk (sum from it in place) after its sender has finished and
// destroyed its transport: briefly (300 ms, within the sender's 2 s linger) and for longer
// than the linger (3000 ms), as a receiver stalled by its host would. Over Fast DDS
// data-sharing the chunk lives in the sender's pool, which Fast DDS unmaps under the
// receiver once the sender's writer is gone: the sender keeps its writers until the
// receiver is done or the linger ends, and the receiver reads through a mapping of its
// own of the pool (stable_mapping.h), which outlives Fast DDS's. Before that, a hold past
// the linger was a SIGSEGV in the receiver.
struct Hold {
  const char* mode;
  int hold_ms;
};
void PrintTo(const Hold& h, std::ostream* os) { *os << h.mode << " " << h.hold_ms << " ms"; }
class HeldChunk : public ::testing::TestWithParam<Hold> {};

TEST_P(HeldChunk, StaysReadableAfterItsSenderEnds) {
  const std::string mode = GetParam().mode;
  const std::string hold = std::to_string(GetParam().hold_ms);
  const std::string name = "held-" + mode + hold;
  const int domain = TestDomain(name);
  const std::string dir = TempDir(name);
  Processes procs;
  std::vector<pid_t> pids;
  for (int r = 0; r < 2; ++r) {
    pids.push_back(
        procs.Start({BinDir() + "/wla3_collective_node", "--rank", std::to_string(r), "--world",
                     "2", "--domain", std::to_string(domain), "--mode", mode, "--hold-ms", hold},
                    dir + "/rank" + std::to_string(r) + ".log"));
    ASSERT_GT(pids.back(), 0);
  }
  for (int r = 0; r < 2; ++r) {
    const int rc = procs.Wait(pids[r], std::chrono::seconds(60));
    const std::string log = ReadAll(dir + "/rank" + std::to_string(r) + ".log");
    EXPECT_EQ(0, rc) << "rank " << r << " log:\n" << log;
    if (r == 1) {
      EXPECT_EQ(1u, Lines(log, "ok held").size()) << log;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Modes, HeldChunk,
                         ::testing::Values(Hold{"shm", 300}, Hold{"dds", 300}, Hold{"net", 300},
                                           Hold{"shm", 3000}, Hold{"dds", 3000}, Hold{"net", 3000}),
                         [](const auto& info) {
                           return std::string(info.param.mode) + "_" +
                                  std::to_string(info.param.hold_ms) + "ms";
                         });

}  // namespace
}  // namespace wla3::testing
