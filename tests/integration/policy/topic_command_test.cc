// `wla3 topic list|echo|hz` against a real wla3-policy and a simulated G1 robot in
// separate processes (private domain): the topics they write are listed with their
// writers, a late echo prints the service's last status (transient-local) as JSON, a
// robot's observations and chunks are echoed as they flow, hz measures the status
// period, and bad input gets its exit code and a message naming what was wrong.
#include <gtest/gtest.h>

#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "wla3/testing/support.h"

namespace wla3 {
namespace {

using testing::BinPath;
using testing::ChildProcess;
using testing::Command;
using testing::RunProcess;
using testing::TempDir;

testing::RunResult Wla3(int domain, std::vector<std::string> args, int64_t ms = 30000) {
  args.insert(args.begin(), {"--domain", std::to_string(domain)});
  auto r = RunProcess(Command(BinPath("wla3"), args), Deadline::InMillis(ms));
  EXPECT_TRUE(r.ok()) << r.status().ToString();
  return r.ok() ? *r : testing::RunResult{};
}

// The JSON lines of `text` (other lines, such as log lines, are skipped).
std::vector<nlohmann::json> JsonLines(const std::string& text) {
  std::vector<nlohmann::json> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    nlohmann::json j = nlohmann::json::parse(line, nullptr, false);
    if (j.is_object()) out.push_back(j);
  }
  return out;
}

TEST(TopicCommand, ListsEchoesAndMeasuresTheRobotAndPolicyTopics) {
  TempDir dir("topic-command");
  const int domain = testing::UniqueDomain();
  auto p = Command(BinPath("wla3-policy"), {"--policy", "zero", "--domain", std::to_string(domain),
                                            "--status-period-ms", "200"});
  p.output_path = dir.File("policy.log");
  auto policy = testing::SpawnReady(p, "wla3-policy ready", Deadline::InMillis(20000));
  ASSERT_TRUE(policy.ok()) << policy.status().ToString();

  // A late joiner gets the status the service last published.
  testing::RunResult echo =
      Wla3(domain, {"topic", "echo", "rt/wla3/policy_status", "--count", "1", "--timeout-s", "15"});
  ASSERT_EQ(echo.exit_code, 0) << echo.output;
  std::vector<nlohmann::json> status = JsonLines(echo.output);
  ASSERT_EQ(status.size(), 1u) << echo.output;
  EXPECT_EQ(status[0]["policy_kind"], "zero-compute");
  EXPECT_EQ(status[0]["embodiment"], "agibot_g1");
  EXPECT_EQ(status[0]["cameras"], (nlohmann::json{"head", "hand_left", "hand_right"}));
  EXPECT_EQ(status[0]["action_low"].size(), 16u);

  // The status every 200 ms: hz sees that period (bounds wide enough for a loaded host).
  testing::RunResult hz =
      Wla3(domain, {"topic", "hz", "/wla3/policy_status", "--window-s", "3", "--json"});
  ASSERT_EQ(hz.exit_code, 0) << hz.output;
  std::vector<nlohmann::json> rate = JsonLines(hz.output);
  ASSERT_EQ(rate.size(), 1u) << hz.output;
  EXPECT_GE(rate[0]["samples"].get<int>(), 3) << hz.output;
  EXPECT_GT(rate[0]["period_mean_ms"].get<double>(), 100) << hz.output;
  EXPECT_LT(rate[0]["period_mean_ms"].get<double>(), 1000) << hz.output;
  EXPECT_LE(rate[0]["period_min_ms"].get<double>(), rate[0]["period_max_ms"].get<double>());

  // A robot: its observations and the service's chunks flow while it runs.
  auto r = Command(BinPath("wla3-g1sim"),
                   {"--domain", std::to_string(domain), "run", "--robot-id", "topic-robot",
                    "--task", "eraser", "--episodes", "1", "--max-steps", "3000", "--rate-hz", "30",
                    "--policy-timeout-ms", "20000"});
  r.output_path = dir.File("robot.log");
  auto robot = ChildProcess::Spawn(r);
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  testing::RunResult chunks =
      Wla3(domain, {"topic", "echo", "rt/wla3/action_chunks", "--count", "2", "--timeout-s", "20"});
  ASSERT_EQ(chunks.exit_code, 0) << chunks.output << "\n--- robot:\n" << (*robot)->Output();
  std::vector<nlohmann::json> c = JsonLines(chunks.output);
  ASSERT_EQ(c.size(), 2u) << chunks.output;
  for (const nlohmann::json& chunk : c) {
    EXPECT_EQ(chunk["robot_id"], "topic-robot");
    EXPECT_EQ(chunk["horizon"], 30);
    ASSERT_EQ(chunk["actions"].size(), 30u);
    EXPECT_EQ(chunk["actions"][0].size(), 16u);  // action_dim valid columns only
  }
  testing::RunResult obs =
      Wla3(domain, {"topic", "echo", "rt/wla3/observations", "--count", "1", "--timeout-s", "20"});
  ASSERT_EQ(obs.exit_code, 0) << obs.output;
  std::vector<nlohmann::json> o = JsonLines(obs.output);
  ASSERT_EQ(o.size(), 1u) << obs.output;
  EXPECT_EQ(o[0]["robot_id"], "topic-robot");
  EXPECT_EQ(o[0]["state"].size(), 16u);
  // Images summarised: each camera's rgb8 frame and 16UC1 depth, sized as they say.
  int rgb = 0;
  for (const nlohmann::json& im : o[0]["images"]) {
    const bool colour = im["encoding"] == "rgb8";
    rgb += colour;
    EXPECT_TRUE(colour || im["encoding"] == "16UC1") << im;
    EXPECT_EQ(im["bytes"], im["height"].get<int>() * im["width"].get<int>() * (colour ? 3 : 2))
        << im;
  }
  EXPECT_EQ(rgb, 3) << obs.output;

  testing::RunResult list = Wla3(domain, {"topic", "list", "--window-s", "3", "--json"});
  ASSERT_EQ(list.exit_code, 0) << list.output;
  std::vector<nlohmann::json> l = JsonLines(list.output);
  ASSERT_EQ(l.size(), 1u) << list.output;
  std::map<std::string, nlohmann::json> by_topic;
  for (const nlohmann::json& t : l[0]["topics"]) by_topic[t["topic"]] = t;
  ASSERT_EQ(by_topic.size(), 5u) << list.output;
  EXPECT_EQ(by_topic["rt/wla3/action_chunks"]["type"], "wla3_msgs::msg::dds_::ActionChunk_");
  // The robot and the service, each once (the probe's own endpoints are left out).
  EXPECT_EQ(by_topic["rt/wla3/observations"]["writers"].get<int>(), 1) << list.output;
  EXPECT_GE(by_topic["rt/wla3/observations"]["readers"].get<int>(), 1) << list.output;
  EXPECT_EQ(by_topic["rt/wla3/action_chunks"]["writers"].get<int>(), 1) << list.output;
  EXPECT_GE(by_topic["rt/wla3/action_chunks"]["readers"].get<int>(), 1) << list.output;
  EXPECT_EQ(by_topic["rt/wla3/policy_status"]["writers"].get<int>(), 1) << list.output;
  EXPECT_EQ(by_topic["rt/wla3/chunk_timing"]["writers"].get<int>(), 1) << list.output;
  EXPECT_EQ(by_topic["rt/wla3/episode_results"]["writers"].get<int>(), 1) << list.output;
  (*robot)->Terminate();
  (*robot)->Wait(Deadline::InMillis(10000));

  // Bad input: an unknown topic is refused naming the known ones; a topic nobody writes
  // times out, saying so.
  testing::RunResult unknown = Wla3(domain, {"topic", "echo", "rt/wla3/nothing"});
  EXPECT_EQ(unknown.exit_code, 4) << unknown.output;
  EXPECT_NE(unknown.output.find("unknown topic 'rt/wla3/nothing' (known: rt/wla3/observations"),
            std::string::npos)
      << unknown.output;
  testing::RunResult silent =
      Wla3(domain, {"topic", "hz", "rt/wla3/episode_results", "--window-s", "1"});
  EXPECT_EQ(silent.exit_code, 3) << silent.output;
  EXPECT_NE(silent.output.find("no sample on rt/wla3/episode_results within 1 s"),
            std::string::npos)
      << silent.output;
  testing::RunResult bad = Wla3(domain, {"topic", "list", "--window-s", "0"});
  EXPECT_EQ(bad.exit_code, 4) << bad.output;
  EXPECT_NE(bad.output.find("--window-s must be within"), std::string::npos) << bad.output;
}

}  // namespace
}  // namespace wla3
