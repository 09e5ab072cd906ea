// DdsTransportOptions: per-mode defaults and refused values, with real participants on a
// private domain (the multi-process behaviour is in tests/integration/collective).
#include "wla3/collective/transport/dds.h"

#include <gtest/gtest.h>

#include "wla3/testing/support.h"

namespace wla3::collective {
namespace {

DdsTransportOptions Options(DdsMode mode) {
  DdsTransportOptions o;
  static const int domain = wla3::testing::UniqueDomain();  // one per process, held to exit
  o.domain = domain;
  o.job = 0xd5;
  o.mode = mode;
  if (mode == DdsMode::kNetwork) o.interfaces = {"127.0.0.1"};
  return o;
}

TEST(DdsTransport, ChunkSizeDefaultsFollowTheMode) {
  // Network: one UDP datagram per chunk; data-sharing: the largest chunk.
  auto net = CreateDdsTransport(Options(DdsMode::kNetwork));
  ASSERT_TRUE(net.ok()) << net.status().ToString();
  EXPECT_EQ(kNetChunkFloats, (*net)->max_chunk_floats());
  EXPECT_LE(kNetChunkFloats * sizeof(float) + 200, 65500u);  // + RTPS headers
  auto shm = CreateDdsTransport(Options(DdsMode::kSharedMemory));
  ASSERT_TRUE(shm.ok()) << shm.status().ToString();
  EXPECT_EQ(kMaxChunkFloats, (*shm)->max_chunk_floats());
  DdsTransportOptions o = Options(DdsMode::kNetwork);
  o.chunk_floats = 1000;
  auto chosen = CreateDdsTransport(o);
  ASSERT_TRUE(chosen.ok()) << chosen.status().ToString();
  EXPECT_EQ(1000u, (*chosen)->max_chunk_floats());
}

TEST(DdsTransport, RefusesOptionsOutsideTheirRangeByName) {
  DdsTransportOptions o = Options(DdsMode::kNetwork);
  o.chunk_floats = kMaxChunkFloats + 1;
  EXPECT_NE(std::string::npos, o.Validate().message().find("chunk_floats must be <= 262144"));
  o = Options(DdsMode::kSharedMemory);
  o.linger_ms = -1;
  EXPECT_NE(std::string::npos, o.Validate().message().find("linger_ms must be >= 0"));
  EXPECT_EQ(Code::kInvalidArgument, CreateDdsTransport(o).status().code());
}

}  // namespace
}  // namespace wla3::collective
