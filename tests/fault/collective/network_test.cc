// Faults of the collective link between hosts. Each worker runs in a network namespace
// of its own (DDS over UDP through a veth and a bridge, no shared memory), and the test
// damages one link or every link:
//   - packet loss: an nftables rule drops each UDP datagram leaving a host with a given
//     probability (1 %, 5 %);
//   - delay and reordering: tc netem, where the kernel has it (sch_netem);
//   - a partition: nftables drops everything on one host's link, for less and for more
//     than the lease, then the rule goes.
// Skipped, with the reason, where namespaces cannot be made or nftables is missing.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "../../integration/collective/netns.h"
#include "fault_cluster.h"

namespace wla3::testing {
namespace {

// The config with member i in namespace i, over UDP.
RegressConfig InNamespaces(const NetNamespaces& hosts, RegressConfig c) {
  c.mode = "net";
  for (int i = 0; i < c.world; ++i) {
    c.prefix.push_back(hosts.Prefix(i));
    c.interface.push_back(hosts.Address(i));
  }
  return c;
}

// An nftables table `name` in member i's namespace whose chains drop what `rule` matches
// on its link, outgoing (and incoming with `both`).
bool Drop(const NetNamespaces& hosts, int i, const std::string& name, const std::string& rule,
          bool both, std::string* why) {
  const std::string link = "\"" + hosts.Link(i) + "\" ";
  std::string commands = "add table inet " + name + "; add chain inet " + name +
                         " out { type filter hook output priority 0; }; add rule inet " + name +
                         " out oifname " + link + rule + " drop";
  if (both)
    commands += "; add chain inet " + name +
                " in { type filter hook input priority 0; }; add rule inet " + name +
                " in iifname " + link + rule + " drop";
  return hosts.Exec(i, "nft '" + commands + "'", why);
}

bool Heal(const NetNamespaces& hosts, int i, const std::string& name) {
  return hosts.Exec(i, "nft delete table inet " + name);
}

struct Timed {
  RegressRun run;
  int64_t wall_ms = 0;
};

// All members started at once, waited for, and read back.
Timed RunAll(Cluster& c) {
  Timed t;
  const int64_t t0 = NowMs();
  for (int m = 0; m < c.config.world; ++m) c.Start(m);
  t.run = c.Collect(c.config.timeout_s);
  t.wall_ms = NowMs() - t0;
  return t;
}

// Every member finished every step with the same parameters, bitwise.
void ExpectIdenticalReplicas(const RegressRun& run, int steps) {
  for (size_t m = 0; m < run.exit_codes.size(); ++m) {
    ASSERT_EQ(0, run.exit_codes[m]) << "member " << m << ":\n" << run.logs[m];
    ASSERT_FALSE(run.steps[m].empty()) << run.logs[m];
    EXPECT_EQ(std::to_string(steps - 1), run.steps[m].back().at("step")) << run.logs[m];
    ASSERT_EQ(run.params[0].size(), run.params[m].size());
    EXPECT_EQ(0, std::memcmp(run.params[0].data(), run.params[m].data(),
                             run.params[0].size() * sizeof(float)))
        << "member " << m << " differs from member 0";
  }
}

// Why nftables cannot be used in the test's namespaces ("" when it can): not installed,
// or a kernel without nf_tables.
std::string NftablesUnusable(const NetNamespaces& hosts) {
  if (std::system("command -v nft >/dev/null 2>&1") != 0)
    return "nft (nftables) is not installed: apt-get install nftables";
  std::string why;
  if (!hosts.Exec(0, "nft 'add table inet probe; delete table inet probe'", &why))
    return "nftables does not work in a network namespace here: " + why;
  return "";
}

class LossOnEveryLink : public ::testing::TestWithParam<int> {};

// Each host drops `percent` % of the UDP datagrams it sends. DDS's reliable channels
// repair the losses (heartbeats and NACKs): training completes on all three with
// replicas identical to each other and to one worker's run; the slowdown against the
// same run on undamaged links is printed (docs/reliability.md records it).
TEST_P(LossOnEveryLink, TrainingCompletesExactly) {
  const int percent = GetParam();
  NetNamespaces hosts(3);
  if (!hosts.ok()) GTEST_SKIP() << "skipped: " << hosts.error();
  if (const std::string why = NftablesUnusable(hosts); !why.empty()) GTEST_SKIP() << why;
  const int steps = 40;
  RegressRun one = RunRegress({.name = "lossref", .world = 1, .steps = steps});
  ASSERT_EQ(0, one.exit_codes[0]) << one.logs[0];
  Cluster clean(InNamespaces(hosts, {.name = "lossclean" + std::to_string(percent),
                                       .world = 3,
                                       .steps = steps}));
  Timed base = RunAll(clean);
  ExpectIdenticalReplicas(base.run, steps);
  for (int i = 0; i < 3; ++i) {
    std::string why;
    ASSERT_TRUE(Drop(hosts, i, "loss",
                     "meta l4proto udp numgen random mod 100 < " + std::to_string(percent), false,
                     &why))
        << why;
  }
  Cluster lossy(InNamespaces(hosts, {.name = "loss" + std::to_string(percent),
                                       .world = 3,
                                       .steps = steps,
                                       .timeout_s = 240}));
  Timed damaged = RunAll(lossy);
  ExpectIdenticalReplicas(damaged.run, steps);
  ASSERT_FALSE(HasFailure());
  for (const auto& line : damaged.run.steps[0]) EXPECT_EQ("3", line.at("world"));
  EXPECT_LE(RelativeDifference(one.params[0], damaged.run.params[0]), 1e-5);
  std::printf("%d %% loss on every link: %lld ms against %lld ms undamaged (x%.2f)\n", percent,
              static_cast<long long>(damaged.wall_ms), static_cast<long long>(base.wall_ms),
              static_cast<double>(damaged.wall_ms) / static_cast<double>(base.wall_ms));
}

INSTANTIATE_TEST_SUITE_P(CollectiveNetwork, LossOnEveryLink, ::testing::Values(1, 5),
                         [](const auto& info) { return std::to_string(info.param) + "pct"; });

// 50 ms of delay on every link, with a quarter of the datagrams reordered. Needs tc
// netem (the kernel's sch_netem).
TEST(CollectiveNetwork, DelayAndReorderingOnEveryLinkTrainingCompletesExactly) {
  NetNamespaces hosts(3);
  if (!hosts.ok()) GTEST_SKIP() << "skipped: " << hosts.error();
  const int steps = 20;
  for (int i = 0; i < 3; ++i) {
    std::string why;
    if (!hosts.Exec(i,
                    "tc qdisc add dev " + hosts.Link(i) +
                        " root netem delay 50ms reorder 25% 50%",
                    &why))
      GTEST_SKIP() << "tc netem is not available here (the kernel lacks sch_netem?): " << why;
  }
  RegressRun one = RunRegress({.name = "delayref", .world = 1, .steps = steps});
  ASSERT_EQ(0, one.exit_codes[0]) << one.logs[0];
  Cluster c(InNamespaces(hosts, {.name = "delay", .world = 3, .steps = steps, .timeout_s = 240}));
  Timed t = RunAll(c);
  ExpectIdenticalReplicas(t.run, steps);
  EXPECT_LE(RelativeDifference(one.params[0], t.run.params[0]), 1e-5);
  std::printf("50 ms delay, 25 %% reordered: %d steps in %lld ms\n", steps,
              static_cast<long long>(t.wall_ms));
}

// Member 2's link is cut (every datagram in and out dropped) for `cut_ms`, then healed.
struct Partition {
  int cut_ms;
};

class PartitionOfOneHost : public ::testing::TestWithParam<Partition> {};

// Shorter than the lease: nobody is declared lost; the step waits and the reliable
// channels deliver after the heal, so all three train every step together. Longer than
// the lease: the two others re-form without member 2 within the lease (plus slack); the
// cut member, alone below min world 2, cannot form a group of its own (no split brain);
// after the heal it re-forms with them in a later generation and takes their state, so
// none of its steps from the old generation is added into theirs. Either way all three end with the same parameters.
TEST_P(PartitionOfOneHost, TheGroupReformsAndNothingStaleIsAdded) {
  const int cut_ms = GetParam().cut_ms;
  NetNamespaces hosts(3);
  if (!hosts.ok()) GTEST_SKIP() << "skipped: " << hosts.error();
  if (const std::string why = NftablesUnusable(hosts); !why.empty()) GTEST_SKIP() << why;
  const int steps = 300;
  RegressRun one = RunRegress({.name = "cutref", .world = 1, .steps = steps});
  ASSERT_EQ(0, one.exit_codes[0]) << one.logs[0];
  Cluster c(InNamespaces(hosts, {.name = "cut" + std::to_string(cut_ms),
                                   .world = 3,
                                   .steps = steps,
                                   .flags = SlowSteps({"--min-world", "2", "--max-world", "3"}, 50),
                                   .timeout_s = 120}));
  for (int m = 0; m < 3; ++m) c.Start(m);
  ASSERT_TRUE(WaitForStep(c.Log(2), 15, std::chrono::seconds(60))) << ReadAll(c.Log(2));
  std::string why;
  ASSERT_TRUE(Drop(hosts, 2, "cut", "", true, &why)) << why;
  const int64_t cut_at = NowMs();
  std::this_thread::sleep_for(std::chrono::milliseconds(cut_ms));
  ASSERT_TRUE(Heal(hosts, 2, "cut"));
  const RegressRun run = c.Collect(120);
  ExpectIdenticalReplicas(run, steps);
  ASSERT_FALSE(HasFailure());
  if (cut_ms < kLeaseMs) {
    for (int m = 0; m < 3; ++m)
      for (const auto& line : run.steps[m]) EXPECT_EQ("3", line.at("world")) << run.logs[m];
  } else {
    for (int m = 0; m < 2; ++m) {
      const int64_t on_two = FirstStepOnWorld(run.steps[m], "2");
      ASSERT_GT(on_two, 0) << "member " << m << " never stepped without the cut one\n"
                           << run.logs[m];
      std::printf("member %d: first step on two workers %lld ms after the cut (lease %d ms)\n",
                  m, static_cast<long long>(on_two - cut_at), kLeaseMs);
      EXPECT_LT(on_two - cut_at, kLeaseMs + 1500) << run.logs[m];
    }
    // The cut member never stepped alone; it rolled back, re-formed with the others in a
    // later generation and took their state there, so its own steps of the old
    // generation were never added into theirs.
    const auto& cut = run.steps[2];
    for (const auto& line : cut) EXPECT_NE("1", line.at("world")) << run.logs[2];
    EXPECT_EQ("3", cut.back().at("world")) << run.logs[2];
    EXPECT_NE(std::string::npos, run.logs[2].find("re-forming")) << run.logs[2];
    size_t k = 0;
    while (k < cut.size() && cut[k].at("gen") == cut.front().at("gen")) ++k;
    ASSERT_LT(k, cut.size()) << "member 2 never joined a later generation\n" << run.logs[2];
    EXPECT_GT(std::stoi(cut[k].at("step")), std::stoi(cut[k - 1].at("step")) + 1)
        << "member 2 resumed from its own stale step, not the others' state\n"
        << run.logs[2];
  }
  EXPECT_LE(RelativeDifference(one.params[0], run.params[0]), 3e-5);
}

INSTANTIATE_TEST_SUITE_P(CollectiveNetwork, PartitionOfOneHost,
                         ::testing::Values(Partition{300}, Partition{3000}),
                         [](const auto& info) {
                           return "cut" + std::to_string(info.param.cut_ms) + "ms";
                         });

}  // namespace
}  // namespace wla3::testing
