#include <gtest/gtest.h>

#include <cstring>

#include "test_util.h"
#include "wla3/collective/broadcast.h"
#include "wla3/collective/reduce.h"

namespace wla3::collective {
namespace {

using testing::RankData;
using testing::RunRanks;

TEST(Reduce, RootGetsRankOrderSumOthersUnchanged) {
  InprocHub hub({.chunk_floats = 100, .depth = 4});
  const size_t n = 1234;
  std::vector<std::vector<float>> out(3);
  RunRanks(hub, 3, {}, [&](int rank, Communicator& comm) {
    Reduce reduce(&comm);
    out[rank] = RankData(rank, n);
    ASSERT_TRUE(reduce.Run(/*root=*/1, out[rank].data(), n, 5).ok());
  });
  const auto x0 = RankData(0, n), x1 = RankData(1, n), x2 = RankData(2, n);
  for (size_t i = 0; i < n; ++i) {
    ASSERT_EQ((x0[i] + x1[i]) + x2[i], out[1][i]);
    ASSERT_EQ(x0[i], out[0][i]);
    ASSERT_EQ(x2[i], out[2][i]);
  }
}

TEST(Broadcast, EveryRankGetsTheRootsBuffer) {
  InprocHub hub({.chunk_floats = 100, .depth = 2});
  const size_t n = 1050;  // more chunks than the stream holds: the root must wait
  std::vector<std::vector<float>> out(4);
  RunRanks(hub, 4, {}, [&](int rank, Communicator& comm) {
    Broadcast broadcast(&comm);
    out[rank] = RankData(rank, n);
    ASSERT_TRUE(broadcast.Run(/*root=*/2, out[rank].data(), n, 0).ok());
  });
  const auto want = RankData(2, n);
  for (int r = 0; r < 4; ++r) {
    ASSERT_EQ(0, std::memcmp(want.data(), out[r].data(), n * sizeof(float))) << "rank " << r;
  }
}

TEST(Broadcast, MissingRootIsReportedByName) {
  InprocHub hub;
  Status s;
  RunRanks(hub, 3, {.timeout_ms = 200}, [&](int rank, Communicator& comm) {
    if (rank != 1) return;
    Broadcast broadcast(&comm);
    std::vector<float> x(10);
    s = broadcast.Run(/*root=*/0, x.data(), x.size(), 9);
  });
  EXPECT_EQ(Code::kTimeout, s.code());
  EXPECT_NE(std::string::npos, s.message().find("broadcast gen 1 step 9")) << s.message();
  EXPECT_NE(std::string::npos, s.message().find("members [0]")) << s.message();
}

}  // namespace
}  // namespace wla3::collective
