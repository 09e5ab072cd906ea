// The policy service and the G1 client in separate processes over DDS (private domain):
// chunks arrive and are executed, episode results are published, status and timing are
// on their topics; and a ROS 2-style reader that knows only the registered type name
// receives the chunks.
#include <gtest/gtest.h>

#include <fastrtps/rtps/common/SerializedPayload.h>
#include <cstring>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/topic/TopicDataType.hpp>
#include <map>
#include <mutex>
#include <regex>
#include <set>
#include <thread>

#include "dds_probe.h"
#include "wla3/testing/support.h"

namespace wla3::policy::test {
namespace {

using testing::BinPath;
using testing::ChildProcess;
using testing::Command;
using testing::TempDir;

int64_t Count(const std::string& text, const std::string& key) {
  std::smatch m;
  const std::regex re(key + "=([0-9]+)");
  int64_t last = -1;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), re); it != std::sregex_iterator();
       ++it)
    last = std::stoll((*it)[1]);
  return last;
}

std::unique_ptr<ChildProcess> StartPolicy(const TempDir& dir, int domain,
                                          std::vector<std::string> args) {
  args.insert(args.end(), {"--domain", std::to_string(domain), "--status-period-ms", "200"});
  auto p = Command(BinPath("wla3-policy"), args);
  p.output_path = dir.File("policy.log");
  auto child = testing::SpawnReady(p, "wla3-policy ready", Deadline::InMillis(20000));
  EXPECT_TRUE(child.ok()) << child.status().ToString();
  if (!child.ok()) return nullptr;
  return std::move(*child);
}

// Starts a simulated G1 robot that runs one 45-step episode of `task` against the
// service on `domain` (`extra`: more flags of `wla3-g1sim run`); its log is dir/ID.log.
std::unique_ptr<ChildProcess> StartRobot(const TempDir& dir, int domain, const std::string& id,
                                         const std::string& task,
                                         const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {
      "--domain", std::to_string(domain), "run",  "--robot-id",  id,   "--task",
      task,       "--episodes",           "1",    "--max-steps", "45", "--rate-hz",
      "0",        "--policy-timeout-ms",  "20000"};
  args.insert(args.end(), extra.begin(), extra.end());
  auto p = Command(BinPath("wla3-g1sim"), args);
  p.output_path = dir.File(id + ".log");
  auto c = ChildProcess::Spawn(p);
  EXPECT_TRUE(c.ok()) << c.status().ToString();
  if (!c.ok()) return nullptr;
  return std::move(*c);
}

// Waits for a robot of StartRobot and checks that its episode ran its 45 steps on
// accepted chunks from the service, none rejected. Returns the robot's output.
std::string ExpectEpisodeOnAcceptedChunks(ChildProcess& robot, ChildProcess& policy) {
  const std::optional<int> rc = robot.Wait(Deadline::InMillis(90000));
  EXPECT_TRUE(rc.has_value()) << "robot still running:\n" << robot.Output();
  if (!rc.has_value()) return robot.Output();
  EXPECT_EQ(*rc, 0) << robot.Output() << "\n--- policy:\n" << policy.Output();
  const std::string out = robot.Output();
  EXPECT_NE(out.find("steps 45 reason step_limit"), std::string::npos) << out;
  EXPECT_GE(Count(out, "chunks_accepted"), 2) << out;
  EXPECT_EQ(Count(out, "rejected"), 0) << out;
  return out;
}

// Two simulated G1 robots (separate processes, their own robot ids) driven by one policy
// service: every episode runs to its end on the service's chunks, each robot's result is
// published, and the service reports both robots and per-chunk timing.
void TwoRobotsClosedLoop(const std::vector<std::string>& policy_args, const std::string& kind) {
  TempDir dir("policy-loop");
  const int domain = testing::UniqueDomain();
  auto participant = dds::Participant::Create(ProbeOptions(domain));
  ASSERT_TRUE(participant.ok()) << participant.status().ToString();
  Collector seen;
  ASSERT_TRUE(seen.Open(**participant).ok());
  auto policy = StartPolicy(dir, domain, policy_args);
  ASSERT_NE(policy, nullptr);

  std::vector<std::unique_ptr<ChildProcess>> robots;
  for (const std::string id : {"g1-left", "g1-right"}) {
    robots.push_back(StartRobot(dir, domain, id, id == "g1-left" ? "eraser" : "trash",
                                {"--result-readers", "1"}));
    ASSERT_NE(robots.back(), nullptr);
  }
  for (auto& r : robots) {
    const std::string out = ExpectEpisodeOnAcceptedChunks(*r, *policy);
    EXPECT_EQ(Count(out, "unknown_observation"), 0) << out;
  }
  ASSERT_TRUE(
      WaitUntil([&] { return seen.Locked([&] { return seen.results.size() >= 2; }); }, 10000));
  ASSERT_TRUE(WaitUntil(
      [&] {
        return seen.Locked([&] {
          const auto* l = seen.RobotLocked("g1-left");
          const auto* r = seen.RobotLocked("g1-right");
          return l && r && l->chunks_published() >= 2 && r->chunks_published() >= 2;
        });
      },
      5000));
  seen.Locked([&] {
    std::set<std::string> result_robots;
    for (const auto& r : seen.results) result_robots.insert(r.robot_id());
    EXPECT_EQ(result_robots, (std::set<std::string>{"g1-left", "g1-right"}));
    const auto& s = seen.last_status;
    EXPECT_EQ(s.policy_kind(), kind);
    EXPECT_EQ(s.embodiment(), "agibot_g1");
    EXPECT_EQ(s.action_dim(), 16);
    EXPECT_EQ(s.horizon(), 30);
    EXPECT_EQ(s.action_low().size(), 16u);
    if (kind == "gpm") {
      // The checkpoint's statistics (make_gpm_checkpoint.cc: G1 home pose, std 0.02 rad).
      ASSERT_EQ(s.action_mean().size(), 16u);
      EXPECT_NEAR(s.action_mean()[3], -1.9f, 1e-6);
      EXPECT_NEAR(s.action_std()[0], 0.02f, 1e-6);
      EXPECT_EQ(s.checkpoint_hash().size(), 64u);
      EXPECT_EQ(s.flow_steps(), 4);
      EXPECT_TRUE(s.rtc());
    }
    EXPECT_EQ(s.chunks_rejected(), 0u);
    for (const char* id : {"g1-left", "g1-right"}) EXPECT_EQ(seen.RobotLocked(id)->state(), "ok");
    EXPECT_FALSE(seen.timings.empty());
    bool guided = false;
    for (const auto& t : seen.timings) {
      EXPECT_GE(t.service_ms(), t.infer_ms());
      EXPECT_GE(t.infer_ms(), 0.0);
      guided |= t.rtc_applied();
    }
    // With --rtc on, every chunk after an episode's first is guided by the one before.
    if (kind == "gpm") {
      EXPECT_TRUE(guided);
    }
    std::set<std::string> chunk_robots(seen.chunk_robots.begin(), seen.chunk_robots.end());
    EXPECT_EQ(chunk_robots, (std::set<std::string>{"g1-left", "g1-right"}));
  });
  policy->Terminate();
  const std::optional<int> rc = policy->Wait(Deadline::InMillis(10000));
  ASSERT_TRUE(rc.has_value());
  EXPECT_EQ(*rc, 0) << policy->Output();
  EXPECT_NE(policy->Output().find("wla3-policy stopped"), std::string::npos);
}

TEST(PolicyLoop, ZeroComputeServiceDrivesTwoG1RobotsOverDds) {
  TwoRobotsClosedLoop({"--policy", "zero"}, "zero-compute");
}

// One service serves robots in their own ROS 2 namespaces beside one on the shared
// topics (--namespaces /,g1a,lab/g1b): each robot runs its episode on chunks that come
// back in its own namespace only, and a robot in a namespace nobody serves is told so.
TEST(PolicyLoop, OneServiceServesRobotsInTheirOwnNamespaces) {
  TempDir dir("policy-namespaces");
  const int domain = testing::UniqueDomain();
  auto participant = dds::Participant::Create(ProbeOptions(domain));
  ASSERT_TRUE(participant.ok()) << participant.status().ToString();
  std::mutex mu;
  std::map<std::string, std::set<std::string>> chunk_robots;  // topic -> robot ids seen
  std::vector<std::unique_ptr<dds::Reader<msg::ActionChunkPubSubType>>> readers;
  for (const std::string topic :
       {"rt/wla3/action_chunks", "rt/g1a/wla3/action_chunks", "rt/lab/g1b/wla3/action_chunks"}) {
    auto r = dds::Reader<msg::ActionChunkPubSubType>::Create(
        **participant, topic, {.reliable = true, .history_depth = 8},
        [&, topic](const msg::ActionChunk& c, const dds::SampleMeta&) {
          std::lock_guard<std::mutex> l(mu);
          chunk_robots[topic].insert(c.robot_id());
        });
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    readers.push_back(std::move(*r));
  }
  auto policy = StartPolicy(dir, domain, {"--policy", "zero", "--namespaces", "/,g1a,lab/g1b"});
  ASSERT_NE(policy, nullptr);
  EXPECT_NE(policy->Output().find("namespaces /,/g1a,/lab/g1b"), std::string::npos)
      << policy->Output();

  const std::vector<std::pair<std::string, std::string>> robots_ns = {
      {"g1-shared", ""}, {"g1-a", "g1a"}, {"g1-b", "/lab/g1b"}};
  std::vector<std::unique_ptr<ChildProcess>> robots;
  for (const auto& [id, ns] : robots_ns) {
    robots.push_back(StartRobot(
        dir, domain, id, "eraser",
        ns.empty() ? std::vector<std::string>{} : std::vector<std::string>{"--namespace", ns}));
    ASSERT_NE(robots.back(), nullptr);
  }
  for (auto& r : robots) {
    const std::string out = ExpectEpisodeOnAcceptedChunks(*r, *policy);
    EXPECT_EQ(Count(out, "other_robot"), 0) << out;  // its topic carries its chunks only
  }
  {
    std::lock_guard<std::mutex> l(mu);
    EXPECT_EQ(chunk_robots["rt/wla3/action_chunks"], std::set<std::string>{"g1-shared"});
    EXPECT_EQ(chunk_robots["rt/g1a/wla3/action_chunks"], std::set<std::string>{"g1-a"});
    EXPECT_EQ(chunk_robots["rt/lab/g1b/wla3/action_chunks"], std::set<std::string>{"g1-b"});
  }

  auto lone = testing::RunProcess(
      Command(BinPath("wla3-g1sim"),
              {"--domain", std::to_string(domain), "run", "--namespace", "g1c", "--episodes", "1",
               "--max-steps", "10", "--policy-timeout-ms", "1500"}),
      Deadline::InMillis(30000));
  ASSERT_TRUE(lone.ok()) << lone.status().ToString();
  EXPECT_NE(lone->exit_code, 0);
  EXPECT_NE(lone->output.find("no policy subscribed to rt/g1c/wla3/observations"),
            std::string::npos)
      << lone->output;
  auto bad = testing::RunProcess(
      Command(BinPath("wla3-policy"), {"--policy", "zero", "--namespaces", "/,g1a,/g1a", "--domain",
                                       std::to_string(domain)}),
      Deadline::InMillis(30000));
  ASSERT_TRUE(bad.ok()) << bad.status().ToString();
  EXPECT_EQ(bad->exit_code, 2) << bad->output;
  EXPECT_NE(bad->output.find("namespace /g1a is named twice"), std::string::npos) << bad->output;
  policy->Terminate();
  ASSERT_TRUE(policy->Wait(Deadline::InMillis(10000)).has_value());
}

// Episode results are transient-local: a tabulator that subscribes after an episode
// ended still receives that episode's result while the robot runs.
TEST(PolicyLoop, AResultsReaderThatJoinsLateGetsEveryEarlierResult) {
  TempDir dir("policy-late-results");
  const int domain = testing::UniqueDomain();
  auto policy = StartPolicy(dir, domain, {"--policy", "zero"});
  ASSERT_NE(policy, nullptr);
  // Three paced episodes of 30 steps (about 1 s each at 30 Hz).
  auto p = Command(
      BinPath("wla3-g1sim"),
      {"--domain", std::to_string(domain), "run", "--robot-id", "g1-late", "--task", "eraser",
       "--episodes", "3", "--max-steps", "30", "--rate-hz", "30", "--policy-timeout-ms", "20000"});
  p.output_path = dir.File("robot.log");
  auto robot = ChildProcess::Spawn(p);
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  ASSERT_TRUE((*robot)->WaitForOutput("episode robot g1-late", Deadline::InMillis(60000)))
      << (*robot)->Output();

  auto participant = dds::Participant::Create(ProbeOptions(domain));
  ASSERT_TRUE(participant.ok()) << participant.status().ToString();
  Collector seen;
  ASSERT_TRUE(seen.Open(**participant).ok());
  const std::optional<int> rc = (*robot)->Wait(Deadline::InMillis(60000));
  ASSERT_TRUE(rc.has_value()) << (*robot)->Output();
  EXPECT_EQ(*rc, 0) << (*robot)->Output();
  ASSERT_TRUE(
      WaitUntil([&] { return seen.Locked([&] { return seen.results.size() >= 3; }); }, 10000))
      << seen.Locked([&] { return seen.results.size(); }) << " results\n"
      << (*robot)->Output();
  seen.Locked([&] {
    std::set<uint64_t> episodes;
    for (const auto& r : seen.results) {
      EXPECT_EQ(r.robot_id(), "g1-late");
      episodes.insert(r.episode_id());
    }
    EXPECT_EQ(episodes.size(), 3u);  // the first one included, each once
    EXPECT_EQ(seen.results.size(), 3u);
  });
  policy->Terminate();
  EXPECT_TRUE(policy->Wait(Deadline::InMillis(10000)).has_value());
}

#ifdef WLA3_POLICY_HAVE_GPM
TEST(PolicyLoop, TinyGpmCheckpointDrivesTwoG1RobotsOverDds) {
  // A real gpm_post checkpoint of an untrained tiny GPM (make_gpm_checkpoint.cc).
  TempDir dir("policy-gpm");
  const std::string ckpt = dir.File("tiny.ckpt");
  auto made = testing::RunProcess(
      Command(BinPath("wla3_make_gpm_checkpoint"), {"--preset", "tiny", "--out", ckpt}),
      Deadline::InMillis(60000));
  ASSERT_TRUE(made.ok());
  ASSERT_EQ(made->exit_code, 0) << made->output;
  TwoRobotsClosedLoop({"--checkpoint", ckpt, "--flow-steps", "4", "--rtc", "on"}, "gpm");
}

TEST(PolicyLoop, BadGpmOptionsAreBadFlags) {
  // Out-of-range inference options are refused before any checkpoint is read (exit 2,
  // not 3: the checkpoint is not at fault).
  TempDir dir("policy-flags");
  const std::string missing = dir.File("not-read.ckpt");
  for (const std::vector<std::string>& extra : std::vector<std::vector<std::string>>{
           {"--threads", "0"}, {"--rtc-max-guidance", "0"}, {"--flow-steps", "0"}}) {
    std::vector<std::string> args = {"--checkpoint", missing, "--domain",
                                     std::to_string(testing::UniqueDomain())};
    args.insert(args.end(), extra.begin(), extra.end());
    auto r = testing::RunProcess(Command(BinPath("wla3-policy"), args), Deadline::InMillis(20000));
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r->exit_code, 2) << extra[0] << ": " << r->output;
    EXPECT_EQ(r->output.find("not-read.ckpt"), std::string::npos) << r->output;
    EXPECT_EQ(r->output.find("wla3-policy ready"), std::string::npos) << r->output;
  }
}
#endif

// A reader that knows nothing of wla3's generated classes: it registers the ROS 2 type
// name as a string and keeps each sample's serialized bytes, as a ROS 2 node with the
// matching message definition (or another vendor's DDS) would see them.
class RawType final : public eprosima::fastdds::dds::TopicDataType {
 public:
  explicit RawType(const char* name) {
    setName(name);
    m_typeSize = 1 << 16;
    m_isGetKeyDefined = false;
  }
  bool serialize(void*, eprosima::fastrtps::rtps::SerializedPayload_t*) override { return false; }
  bool deserialize(eprosima::fastrtps::rtps::SerializedPayload_t* payload, void* data) override {
    auto* bytes = static_cast<std::vector<uint8_t>*>(data);
    bytes->assign(payload->data, payload->data + payload->length);
    return true;
  }
  std::function<uint32_t()> getSerializedSizeProvider(void*) override {
    return [] { return 1u << 16; };
  }
  void* createData() override { return new std::vector<uint8_t>(); }
  void deleteData(void* data) override { delete static_cast<std::vector<uint8_t>*>(data); }
  bool getKey(void*, eprosima::fastrtps::rtps::InstanceHandle_t*, bool) override { return false; }
};

struct RawPubSub {
  using type = std::vector<uint8_t>;
};

// Reads the leading fields of an ActionChunk_ from plain little-endian CDR (XCDR1):
// 4-byte encapsulation header, then version (uint32), robot_id (uint32 length with the
// NUL, bytes), padding to 8, episode_id, seq, obs_seq (uint64).
struct ChunkHead {
  uint32_t version = 0;
  std::string robot_id;
  uint64_t episode_id = 0, seq = 0, obs_seq = 0;
};
bool ParseChunkHead(const std::vector<uint8_t>& b, ChunkHead* h) {
  if (b.size() < 32 || b[0] != 0x00 || b[1] != 0x01) return false;  // CDR_LE
  const uint8_t* p = b.data() + 4;
  const size_t n = b.size() - 4;
  auto u32 = [&](size_t off) {
    uint32_t v;
    std::memcpy(&v, p + off, 4);
    return v;
  };
  h->version = u32(0);
  const uint32_t len = u32(4);
  if (len == 0 || 8 + len > n) return false;
  h->robot_id.assign(reinterpret_cast<const char*>(p + 8), len - 1);
  size_t off = (8 + len + 7) / 8 * 8;
  if (off + 24 > n) return false;
  std::memcpy(&h->episode_id, p + off, 8);
  std::memcpy(&h->seq, p + off + 8, 8);
  std::memcpy(&h->obs_seq, p + off + 16, 8);
  return true;
}

TEST(Ros2StyleReader, ReceivesActionChunksUnderTheRos2TypeName) {
  namespace fdds = eprosima::fastdds::dds;
  TempDir dir("policy-ros2");
  const int domain = testing::UniqueDomain();
  auto policy = StartPolicy(dir, domain, {"--policy", "zero"});
  ASSERT_NE(policy, nullptr);

  // The ROS 2-style side: its own participant with only the raw type registered.
  auto reader_p = dds::Participant::Create(ProbeOptions(domain));
  ASSERT_TRUE(reader_p.ok()) << reader_p.status().ToString();
  auto topic = (*reader_p)->GetTopic("rt/wla3/action_chunks",
                                     new RawType("wla3_msgs::msg::dds_::ActionChunk_"));
  ASSERT_TRUE(topic.ok()) << topic.status().ToString();
  fdds::DataReaderQos rq = (*reader_p)->subscriber()->get_default_datareader_qos();
  rq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  rq.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  rq.history().depth = 8;
  fdds::DataReader* reader = (*reader_p)->subscriber()->create_datareader(*topic, rq);
  ASSERT_NE(reader, nullptr);

  // The robot side publishes observations with the generated type.
  auto robot_p = dds::Participant::Create(ProbeOptions(domain));
  ASSERT_TRUE(robot_p.ok());
  auto obs_writer = dds::Writer<msg::ObservationPubSubType>::Create(
      **robot_p, "rt/wla3/observations", {.reliable = false, .history_depth = 1});
  ASSERT_TRUE(obs_writer.ok());
  ASSERT_TRUE((*obs_writer)->WaitForReaders(1, Deadline::InMillis(10000)));

  std::vector<ChunkHead> got;
  const Deadline deadline = Deadline::InMillis(15000);
  uint64_t seq = 0;
  while (got.size() < 3 && !deadline.Expired()) {
    ASSERT_TRUE((*obs_writer)->Write(MakeObservation("ros2-robot", ++seq)).ok());
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::vector<uint8_t> bytes;
    fdds::SampleInfo info;
    while (reader->take_next_sample(&bytes, &info) ==
           eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      ChunkHead h;
      ASSERT_TRUE(ParseChunkHead(bytes, &h)) << bytes.size() << " bytes";
      got.push_back(h);
    }
  }
  ASSERT_GE(got.size(), 3u) << policy->Output();
  for (const ChunkHead& h : got) {
    EXPECT_EQ(h.version, 1u);
    EXPECT_EQ(h.robot_id, "ros2-robot");
    EXPECT_EQ(h.episode_id, 1u);
    EXPECT_GE(h.obs_seq, 1u);
    EXPECT_LE(h.obs_seq, seq);
  }
  EXPECT_EQ(got.back().seq, got.size()) << "chunk seq counts the robot's chunks from 1";
  (*reader_p)->subscriber()->delete_datareader(reader);
}

}  // namespace
}  // namespace wla3::policy::test
