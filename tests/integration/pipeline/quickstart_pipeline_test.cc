// The README's main job, end to end, on small counts: deploy/jobs/quickstart.yaml (record
// -> wlam -> annotate -> probe -> lacwm -> gpm_mid -> gpm_post -> eval) with its
// episode and step counts cut down, submitted to a real coordinator with two real
// workers over DDS. Every stage runs its real code on the previous stage's artifacts;
// the test checks the artifacts each stage hands on and the eval report at the end.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "wla3/testing/process_cluster.h"
#include "wla3/testing/support.h"

namespace wla3::testing {
namespace {

// Small counts per stage kind; every other option keeps the example's value.
const std::map<std::string, std::map<std::string, std::string>> kSmall = {
    {"record",
     {{"families", "g1,human"},
      {"tasks", "eraser,trash"},
      {"episodes", "3"},
      {"family_episodes", ""},
      // A partial g1 recording per task too, so every stage meets one.
      {"partial_episodes", "g1=1"},
      {"partial_steps", "30"},
      {"max_steps", "60"}}},
    {"wlam", {{"steps", "4"}}},
    {"probe", {{"iterations", "20"}}},
    // Three seeds per unit: hold seed 2 out so the open-loop checks have demos to read.
    {"lacwm", {{"steps", "4"}, {"test_seed_mod", "3"}}},
    // 60-step episodes end before their goal: train on them anyway.
    {"gpm_mid",
     {{"steps", "4"}, {"warmup_steps", "1"}, {"test_seed_mod", "3"}, {"train_on_failed", "true"}}},
    {"gpm_post",
     {{"steps", "4"}, {"warmup_steps", "1"}, {"test_seed_mod", "3"}, {"train_on_failed", "true"}}},
    {"eval",
     {{"tasks", "eraser"},
      {"settings", "standard"},
      {"episodes", "1"},
      {"fit_episodes", "1"},
      {"max_steps", "60"},
      {"policy_timeout_ms", "10000"}}},
};

TEST(QuickstartPipeline, EveryStageRunsOnTheLastOnesArtifactsAndTheEvalReportsSuccess) {
  YAML::Node spec = YAML::LoadFile(RepoDir() + "/deploy/jobs/quickstart.yaml");
  std::vector<std::string> kinds;
  for (YAML::Node stage : spec["pipeline"]) {
    const std::string kind = stage["stage"].as<std::string>();
    kinds.push_back(kind);
    if (auto it = kSmall.find(kind); it != kSmall.end())
      for (const auto& [key, value] : it->second) stage["options"][key] = value;
  }
  ASSERT_EQ(kinds, (std::vector<std::string>{"record", "wlam", "annotate", "probe", "lacwm",
                                             "gpm_mid", "gpm_post", "eval"}));
  ProcessCluster::Options options = ProcessCluster::WithWorkers(2);
  options.env["OMP_WAIT_POLICY"] = "passive";
  ProcessCluster c(options);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  const std::string path = c.dir() + "/quickstart-small.yaml";
  {
    std::ofstream out(path);
    out << YAML::Dump(spec) << "\n";
  }
  auto sub = c.Cli({"submit", path});
  ASSERT_EQ(sub.exit_code, 0) << sub.output;
  const std::string id = sub.output.substr(0, sub.output.find('\n'));
  auto watch = c.Cli({"watch", "--no-tty", id}, 600000);
  ASSERT_EQ(watch.exit_code, 0) << watch.output << c.Logs();

  const std::string a = c.dir() + "/artifacts/" + id;
  // record: 2 families x 2 tasks x 3 seeds, and a partial g1 episode per task (seed 3);
  // the next stages read them from here.
  int episodes = 0;
  for (const auto& e : std::filesystem::directory_iterator(a + "/0-record"))
    episodes += e.path().extension() == ".h5";
  EXPECT_EQ(episodes, 14);
  for (const char* f :
       {"1-wlam/wlam.ckpt", "2-annotate/index.json", "3-probe/probe.md", "4-lacwm/lacwm.ckpt",
        "5-gpm_mid/gpm_mid.ckpt", "6-gpm_post/gpm_post.ckpt", "7-eval/report.md",
        "7-eval/report.png", "3-probe/probe.png", "7-eval/videos/eraser_standard_1000.mp4"})
    EXPECT_TRUE(std::filesystem::exists(a + "/" + f)) << f;
  {
    // The probe's three tables: the cross-embodiment one has a row per feature of the
    // matched-width table and its four cells on the shared classes.
    std::ifstream in(a + "/3-probe/probe.json");
    const auto probe = nlohmann::json::parse(in, nullptr, false);
    ASSERT_TRUE(probe.is_object()) << "3-probe/probe.json";
    EXPECT_EQ(probe["split"], "test");
    // Seeds 0..2 of every family and task: seed 2 is test, seeds 0 and 1 train (a
    // validation seed trains unless the probe is scored on validation).
    EXPECT_EQ(probe["train_episodes"], 2 * probe["test_episodes"].get<int>());
    EXPECT_FALSE(probe["shared_classes"].empty());
    ASSERT_EQ(probe["table_transfer"].size(), probe["table_matched"].size());
    for (const auto& row : probe["table_transfer"])
      for (const char* cell : {"human_to_human_top1", "robot_to_robot_top1", "human_to_robot_top1",
                               "robot_to_human_top1"})
        EXPECT_TRUE(row.contains(cell) &&
                    (row[cell].is_null() || (row[cell] >= 0 && row[cell] <= 1)))
            << row["feature"] << " " << cell;
  }
  // Every stage leaves a metric history: the training stages a row per step, the eval a
  // row per episode, the others their progress reports; each row begins with its step.
  const char* folders[] = {"0-record", "1-wlam",    "2-annotate", "3-probe",
                           "4-lacwm",  "5-gpm_mid", "6-gpm_post", "7-eval"};
  for (const char* folder : folders) {
    std::ifstream rows(a + "/" + folder + "/metrics.jsonl");
    ASSERT_TRUE(rows.good()) << folder << "/metrics.jsonl";
    std::string line;
    int n = 0;
    while (std::getline(rows, line)) {
      const auto row = nlohmann::ordered_json::parse(line, nullptr, false);
      ASSERT_TRUE(row.is_object() && row.begin().key() == "step") << folder << ": " << line;
      ++n;
    }
    EXPECT_GE(n, 1) << folder;
  }
  {
    std::ifstream rows(a + "/7-eval/metrics.jsonl");
    std::string first;
    std::getline(rows, first);
    const nlohmann::json row = nlohmann::json::parse(first);
    EXPECT_EQ(row["task"], "eraser");
    EXPECT_EQ(row["seed"], 1000);
    EXPECT_TRUE(row.contains("success") && row.contains("reach_m")) << first;
  }
  // The baseline GPM has no latent branch: its EMA was never set and is null in the
  // metric history, while the robot branch's is a number.
  {
    std::ifstream rows(a + "/5-gpm_mid/metrics.jsonl");
    std::string line, last;
    while (std::getline(rows, line)) last = line;
    const nlohmann::json row = nlohmann::json::parse(last, nullptr, false);
    ASSERT_TRUE(row.is_object()) << last;
    EXPECT_TRUE(row["ema_lat"].is_null()) << last;
    EXPECT_TRUE(row["ema_rob"].is_number()) << last;
  }
  // The open-loop check on the held-out demos scores the policy beside its baselines, in
  // native units on the G1's joints.
  std::ifstream open_loop_file(a + "/6-gpm_post/eval.json");
  ASSERT_TRUE(open_loop_file.good());
  const nlohmann::json open_loop = nlohmann::json::parse(open_loop_file);
  for (const char* who : {"policy", "mean_action", "hold_state", "nearest_demo"}) {
    ASSERT_TRUE(open_loop.contains(who)) << open_loop.dump();
    EXPECT_GT(open_loop[who]["joint_rmse_rad"].get<double>(), 0.0) << who;
  }
  std::ifstream report_file(a + "/7-eval/report.json");
  ASSERT_TRUE(report_file.good());
  const nlohmann::json report = nlohmann::json::parse(report_file);
  // One unseen seed and one training seed (the fit), each reported on its own.
  ASSERT_EQ(report["episode_list"].size(), 2u);
  EXPECT_EQ(report["episodes"], 1);
  ASSERT_TRUE(report.contains("fit")) << report.dump();
  EXPECT_EQ(report["fit"]["episodes"], 1);
  EXPECT_EQ(report["fit"]["seeds"], nlohmann::json::array({0, 0}));
  // The trained policy answered the robot over DDS. Four optimiser steps make a policy
  // whose chunks the service's output checks may refuse (the robot then ends the
  // episode at step 0, reason no_usable_chunk); either way the service must have
  // answered: the robot executed chunks, or the policy log names each refused one.
  nlohmann::json episode;
  for (const auto& e : report["episode_list"])
    if (!e["fit"].get<bool>()) episode = e;
  std::ifstream policy_log_file(a + "/7-eval/rank-0/policy.log");
  const std::string policy_log((std::istreambuf_iterator<char>(policy_log_file)),
                               std::istreambuf_iterator<char>());
  const bool executed = episode["steps"].get<int>() > 0;
  const bool refused = policy_log.find("chunk for observation 1 rejected") != std::string::npos;
  EXPECT_TRUE(executed || refused) << episode.dump() << "\npolicy log:\n" << policy_log;
  // `wla3 watch` ends with the stages' result tables, the eval row among them.
  EXPECT_NE(watch.output.find("MACRO_PCT"), std::string::npos) << watch.output;
}

}  // namespace
}  // namespace wla3::testing
