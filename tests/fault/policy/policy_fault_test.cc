// Policy-service faults over DDS: bad observations (wrong image size, missing camera,
// NaN state, unknown embodiment) put only that robot in an error state on the status
// topic while another robot keeps being served; a flood of fake robots is refused within
// a memory bound while a real robot keeps its chunks; checkpoints the service cannot
// serve are refused at start-up with a message that says why.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <iostream>
#include <limits>
#include <thread>

#include "dds_probe.h"
#include "wla3/testing/proc_status.h"
#include "wla3/testing/support.h"
#ifdef WLA3_POLICY_HAVE_GPM
#include "wla3/models/wlam/wlam.h"
#include "wla3/nn/checkpoint.h"
#include "wla3/nn/layers.h"
#endif
#include "wla3/policy/policy.h"

namespace wla3::policy::test {
namespace {

using testing::BinPath;
using testing::ChildProcess;
using testing::Command;
using testing::RssKiB;
using testing::TempDir;

// The zero-compute service on `domain` with `extra` flags, once it is ready (its status
// every 200 ms); null after a failed expectation.
std::unique_ptr<ChildProcess> StartZeroPolicy(const TempDir& dir, int domain,
                                              const std::vector<std::string>& extra) {
  std::vector<std::string> args = {"--policy",           "zero", "--domain", std::to_string(domain),
                                   "--status-period-ms", "200"};
  args.insert(args.end(), extra.begin(), extra.end());
  auto p = Command(BinPath("wla3-policy"), args);
  p.output_path = dir.File("policy.log");
  auto policy = ChildProcess::Spawn(p);
  EXPECT_TRUE(policy.ok()) << policy.status().ToString();
  if (!policy.ok()) return nullptr;
  std::unique_ptr<ChildProcess> child = std::move(policy).value();
  EXPECT_TRUE(child->WaitForOutput("wla3-policy ready", Deadline::InMillis(20000)))
      << child->Output();
  return child;
}

TEST(PolicyFaults, BadObservationsAreErrorsForThatRobotWhileOthersAreServed) {
  TempDir dir("policy-fault");
  const int domain = testing::UniqueDomain();
  auto policy = StartZeroPolicy(dir, domain, {"--log-level", "info"});
  ASSERT_NE(policy, nullptr);

  auto participant = dds::Participant::Create(ProbeOptions(domain));
  ASSERT_TRUE(participant.ok()) << participant.status().ToString();
  Collector seen;
  ASSERT_TRUE(seen.Open(**participant).ok());
  auto writer = dds::Writer<msg::ObservationPubSubType>::Create(
      **participant, "rt/wla3/observations", {.reliable = false, .history_depth = 1});
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE((*writer)->WaitForReaders(1, Deadline::InMillis(10000)));

  struct Bad {
    std::string robot, code;
    msg::Observation (*make)(uint64_t seq);
  };
  const std::vector<Bad> bad = {
      {"bad-size", "wrong_image_size",
       [](uint64_t s) { return MakeObservation("bad-size", s, policy::kMinCameraSize - 1); }},
      {"no-camera", "missing_camera",
       [](uint64_t s) {
         msg::Observation o = MakeObservation("no-camera", s);
         o.images().pop_back();
         return o;
       }},
      {"nan-state", "non_finite_state",
       [](uint64_t s) {
         msg::Observation o = MakeObservation("nan-state", s);
         o.state()[5] = std::numeric_limits<float>::quiet_NaN();
         return o;
       }},
      {"other-body", "unknown_embodiment",
       [](uint64_t s) {
         msg::Observation o = MakeObservation("other-body", s);
         o.embodiment("unitree_h1");
         return o;
       }},
  };
  auto all_reported = [&] {
    return seen.Locked([&] {
      for (const Bad& b : bad) {
        const auto* r = seen.RobotLocked(b.robot);
        if (r == nullptr || r->state() != "error") return false;
      }
      const auto* g = seen.RobotLocked("good");
      return g != nullptr && g->state() == "ok" && g->chunks_published() >= 5;
    });
  };
  const Deadline deadline = Deadline::InMillis(20000);
  for (uint64_t seq = 1; !all_reported() && !deadline.Expired(); ++seq) {
    for (const Bad& b : bad) ASSERT_TRUE((*writer)->Write(b.make(seq)).ok());
    ASSERT_TRUE((*writer)->Write(MakeObservation("good", seq)).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  ASSERT_TRUE(all_reported()) << policy->Output();
  seen.Locked([&] {
    for (const Bad& b : bad) {
      const auto* r = seen.RobotLocked(b.robot);
      EXPECT_EQ(r->error_code(), b.code) << b.robot << ": " << r->error_detail();
      EXPECT_FALSE(r->error_detail().empty());
      EXPECT_GE(r->bad_observations(), 1u);
      EXPECT_EQ(r->chunks_published(), 0u);
    }
    EXPECT_GE(seen.last_status.bad_observations(), bad.size());
    // Only the good robot ever got a chunk.
    for (const std::string& r : seen.chunk_robots) EXPECT_EQ(r, "good");
    EXPECT_GE(seen.chunk_robots.size(), 5u);
  });
  // The service is still healthy and stops cleanly.
  policy->Terminate();
  const std::optional<int> rc = policy->Wait(Deadline::InMillis(10000));
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0) << policy->Output();
}

// A flood of observations from 1000 robot keys that do not exist (128 px cameras, as
// fast as the test can write them) while a real robot runs its episodes: the service
// tracks at most --max-robots robots, refuses and counts the rest, stays within a memory
// bound that holding every fake robot's observation breaks (1000 × 147 KiB of images;
// with --max-robots 2000 the service grew by 157 MiB), and the real robot, tracked
// first, keeps getting its chunks.
TEST(PolicyFaults, AThousandFakeRobotsDoNotGrowTheServiceAndTheRealRobotKeepsItsChunks) {
  TempDir dir("policy-flood");
  const int domain = testing::UniqueDomain();
  auto policy = StartZeroPolicy(dir, domain, {"--max-robots", "8"});
  ASSERT_NE(policy, nullptr);
  auto participant = dds::Participant::Create(ProbeOptions(domain));
  ASSERT_TRUE(participant.ok()) << participant.status().ToString();
  Collector seen;
  ASSERT_TRUE(seen.Open(**participant).ok());

  auto r =
      Command(BinPath("wla3-g1sim"), {"--domain", std::to_string(domain), "run", "--robot-id",
                                      "real", "--task", "eraser", "--episodes", "2", "--max-steps",
                                      "150", "--rate-hz", "30", "--policy-timeout-ms", "5000"});
  r.output_path = dir.File("robot.log");
  auto robot = ChildProcess::Spawn(r);
  ASSERT_TRUE(robot.ok());
  auto real_served = [&](uint64_t at_least) {
    return seen.Locked([&] {
      const auto* real = seen.RobotLocked("real");
      return real != nullptr && real->chunks_published() >= at_least;
    });
  };
  ASSERT_TRUE(WaitUntil([&] { return real_served(1); }, 30000)) << (*robot)->Output();
  const int64_t rss_before = RssKiB(policy->pid());
  ASSERT_GT(rss_before, 0);

  auto writer = dds::Writer<msg::ObservationPubSubType>::Create(
      **participant, "rt/wla3/observations", {.reliable = false, .history_depth = 1});
  ASSERT_TRUE(writer.ok());
  ASSERT_TRUE((*writer)->WaitForReaders(1, Deadline::InMillis(10000)));
  std::vector<msg::Observation> fakes;
  for (int i = 0; i < 1000; ++i)
    fakes.push_back(MakeObservation("fake-" + std::to_string(i), 1, 128));
  int64_t rss_peak = rss_before, written = 0;
  uint64_t real_chunks_at_start = 0;
  seen.Locked([&] { real_chunks_at_start = seen.RobotLocked("real")->chunks_published(); });
  const Deadline flood_end = Deadline::InMillis(4000);
  for (uint64_t round = 1; !flood_end.Expired(); ++round) {
    for (auto& o : fakes) {
      o.seq(round);
      o.step(static_cast<uint32_t>(round));
      if ((*writer)->Write(o).ok()) ++written;
    }
    rss_peak = std::max(rss_peak, RssKiB(policy->pid()));
  }
  // The real robot kept being served through the flood and finishes its episodes.
  EXPECT_TRUE(real_served(real_chunks_at_start + 3)) << (*robot)->Output();
  const std::optional<int> rc = (*robot)->Wait(Deadline::InMillis(60000));
  ASSERT_TRUE(rc.has_value()) << (*robot)->Output();
  EXPECT_EQ(*rc, 0) << (*robot)->Output() << "\n--- policy:\n" << policy->Output();
  EXPECT_NE((*robot)->Output().find("steps 150 reason step_limit"), std::string::npos)
      << (*robot)->Output();
  rss_peak = std::max(rss_peak, RssKiB(policy->pid()));
  EXPECT_LT(rss_peak - rss_before, 64 * 1024)
      << "the service grew from " << rss_before << " to " << rss_peak << " KiB";
  ASSERT_TRUE(WaitUntil(
      [&] { return seen.Locked([&] { return seen.last_status.robots_refused() > 0; }); }, 5000));
  seen.Locked([&] {
    EXPECT_LE(seen.last_status.robots().size(), 8u);
    std::cout << "flood: " << written << " observations of 1000 fake robots, "
              << seen.last_status.robots_refused() << " refused; service RSS " << rss_before
              << " -> " << rss_peak << " KiB\n";
  });
  policy->Terminate();
  ASSERT_TRUE(policy->Wait(Deadline::InMillis(10000)).has_value());
}

testing::RunResult RunPolicy(std::vector<std::string> args) {
  args.insert(args.end(), {"--domain", std::to_string(testing::UniqueDomain())});
  auto r = testing::RunProcess(Command(BinPath("wla3-policy"), args), Deadline::InMillis(20000));
  EXPECT_TRUE(r.ok());
  return r.ok() ? *r : testing::RunResult{};
}

TEST(PolicyFaults, UnusableCheckpointsAreRefusedAtStartUp) {
  TempDir dir("policy-ckpt");
  testing::RunResult r = RunPolicy({"--checkpoint", dir.File("missing.ckpt")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("missing.ckpt"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("wla3-policy ready"), std::string::npos) << r.output;
  {
    std::ofstream f(dir.File("garbage.ckpt"));
    f << "not a checkpoint";
  }
  r = RunPolicy({"--checkpoint", dir.File("garbage.ckpt")});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.output.find("garbage.ckpt"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("wla3-policy ready"), std::string::npos) << r.output;
  r = RunPolicy({});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--checkpoint PATH is required"), std::string::npos) << r.output;
  r = RunPolicy({"--policy", "zero", "--rtc", "maybe"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("--rtc must be on or off"), std::string::npos) << r.output;
}

#ifdef WLA3_POLICY_HAVE_GPM
TEST(PolicyFaults, ACheckpointOfAnotherKindIsRefusedWithTheKindFound) {
  // A valid checkpoint file whose model config is a WLAM's: the checkpoint library
  // accepts it, the policy must refuse it by kind.
  TempDir dir("policy-kind");
  auto wlam = models::wlam::WlamOptions::Preset("tiny");
  ASSERT_TRUE(wlam.ok());
  nn::ParameterArena arena(1);
  nn::Linear fc(arena, "probe.fc", 4, 4);
  const std::string path = dir.File("wlam.ckpt");
  ASSERT_TRUE(nn::SaveCheckpoint(path, wlam->ConfigString(), arena, nn::TrainingState{}).ok());
  testing::RunResult r = RunPolicy({"--checkpoint", path});
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_NE(r.output.find("wlam"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("gpm_post"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("wla3-policy ready"), std::string::npos) << r.output;
}
#endif

}  // namespace
}  // namespace wla3::policy::test
