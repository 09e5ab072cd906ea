// Policy-service faults over DDS: bad observations (wrong image size, missing camera,
// NaN state, unknown embodiment) put only that robot in an error state on the status
// topic while another robot keeps being served; checkpoints the service cannot serve
// are refused at start-up with a message that says why.
#include <gtest/gtest.h>

#include <fstream>
#include <limits>
#include <thread>

#include "dds_probe.h"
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
using testing::TempDir;

TEST(PolicyFaults, BadObservationsAreErrorsForThatRobotWhileOthersAreServed) {
  TempDir dir("policy-fault");
  const int domain = testing::UniqueDomain();
  auto p = Command(BinPath("wla3-policy"), {"--policy", "zero", "--domain", std::to_string(domain),
                                            "--status-period-ms", "200", "--log-level", "info"});
  p.output_path = dir.File("policy.log");
  auto policy = ChildProcess::Spawn(p);
  ASSERT_TRUE(policy.ok());
  ASSERT_TRUE((*policy)->WaitForOutput("wla3-policy ready", Deadline::InMillis(20000)));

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
  ASSERT_TRUE(all_reported()) << (*policy)->Output();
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
  (*policy)->Terminate();
  const std::optional<int> rc = (*policy)->Wait(Deadline::InMillis(10000));
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0) << (*policy)->Output();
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
