// The exactness test with every worker in its own network namespace (a host of its own
// as far as DDS is concerned: no shared memory, UDP over veth and a bridge).
#include <gtest/gtest.h>

#include "netns.h"
#include "regress_runs.h"

namespace wla3::testing {
namespace {

TEST(RegressAcrossHosts, ThreeWorkersInSeparateNetworkNamespacesMatchOneWorker) {
  NetNamespaces hosts(3);
  if (!hosts.ok()) GTEST_SKIP() << "skipped: " << hosts.error();
  const int steps = 30;
  RegressRun one = RunRegress({.name = "nsref", .world = 1, .steps = steps});
  ASSERT_EQ(0, one.exit_codes[0]) << one.logs[0];
  RegressConfig c{.name = "ns3", .world = 3, .mode = "net", .steps = steps};
  for (int i = 0; i < 3; ++i) {
    c.prefix.push_back(hosts.Prefix(i));
    c.interface.push_back(hosts.Address(i));
  }
  RegressRun run = RunRegress(c);
  for (int m = 0; m < 3; ++m) {
    ASSERT_EQ(0, run.exit_codes[m]) << "member " << m << ":\n" << run.logs[m];
    ASSERT_EQ(static_cast<size_t>(steps), run.steps[m].size());
    EXPECT_EQ(0, std::memcmp(run.params[0].data(), run.params[m].data(),
                             run.params[0].size() * sizeof(float)));
    for (int s = 0; s < steps; ++s)
      EXPECT_EQ(run.steps[0][s].at("ema0"), run.steps[m][s].at("ema0"));
  }
  const double rel = RelativeDifference(one.params[0], run.params[0]);
  std::printf("3 namespaces vs 1 worker: relative L2 difference %.3g\n", rel);
  EXPECT_LE(rel, 1e-5);
}

}  // namespace
}  // namespace wla3::testing
