// The eval stage: the Figure-6 aggregation (per task, per setting, macro over tasks), the
// report files, and a real run of the stage in-process: its rank starts wla3-policy
// (zero-compute) and wla3-g1sim run as child processes over a private DDS domain.
#include "wla3/stages/eval_stage.h"
#include "wla3/stages/stage_registry.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "wla3/data/episode.h"
#include "wla3/jobs/stage_schema.h"
#include "wla3/testing/browser.h"
#include "wla3/testing/recording_reporter.h"
#include "wla3/testing/support.h"

namespace wla3::stages {
namespace {

TEST(EvalSummary, RatesPerTaskPerSettingAndTheMacroAverageOverTasks) {
  std::vector<EvalEpisode> e;
  auto add = [&](const char* t, const char* s, bool ok, int grasp = -1) {
    e.push_back({t, s, 0, ok, 10, "", false, grasp});
  };
  // book: 3 of 4; eraser: 1 of 2 (only standard) -> macro (0.75 + 0.5) / 2, not 4/6.
  add("book", "standard", true, 40);
  add("book", "standard", true, 41);
  add("book", "spatial", true, 50);
  add("book", "spatial", false, 60);  // held the book and still failed
  add("eraser", "standard", true);
  add("eraser", "standard", false);
  const EvalSummary s = SummariseEval(e);
  ASSERT_EQ(s.tasks, (std::vector<std::string>{"eraser", "book"}));  // the paper's order
  ASSERT_EQ(s.settings, (std::vector<std::string>{"standard", "spatial"}));
  EXPECT_DOUBLE_EQ(s.task_rate[0], 0.5);
  EXPECT_DOUBLE_EQ(s.task_rate[1], 0.75);
  EXPECT_DOUBLE_EQ(s.setting_rate[0], 0.75);
  EXPECT_DOUBLE_EQ(s.setting_rate[1], 0.5);
  EXPECT_DOUBLE_EQ(s.macro, 0.625);
  EXPECT_LT(s.cell_rate[0][1], 0);  // eraser/spatial: no episodes
  EXPECT_EQ(s.episodes, 6);
  EXPECT_EQ(s.successes, 4);
  EXPECT_EQ(s.grasped, 4);  // the book episodes
  EXPECT_EQ(s.failed_after_grasp, 1);
  const std::string md = EvalMarkdown(s);
  EXPECT_NE(md.find("| eraser | 50.0 | – | 50.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("| book | 100.0 | 50.0 | 75.0 |"), std::string::npos) << md;
  EXPECT_NE(md.find("**62.5** (macro)"), std::string::npos) << md;
  EXPECT_NE(md.find("held the object in 4 of 6 episodes; of the 2 failures, 1 never held it and "
                    "1 held it"),
            std::string::npos)
      << md;
}

TEST(EvalSummary, TheMissOfFailuresThatNeverHeldTheObjectIsTheirMedianReach) {
  auto episode = [](bool ok, int grasp, double reach) {
    EvalEpisode e{"trash", "standard", 0, ok, 10, "", false, grasp};
    e.reach_m = reach;
    return e;
  };
  // Only failures that never held the object count: not the success, not the failure
  // that held it, not the episode whose simulator did not report a reach.
  EvalSummary s =
      SummariseEval({episode(true, -1, 0.30), episode(false, 40, 0.20), episode(false, -1, 0.08),
                     episode(false, -1, 0.02), episode(false, -1, 0.05), episode(false, -1, -1)});
  EXPECT_DOUBLE_EQ(s.never_held_median_reach_m, 0.05);
  EXPECT_NE(EvalMarkdown(s).find("came within a median 5.0 cm of the object's centre"),
            std::string::npos)
      << EvalMarkdown(s);
  s = SummariseEval({episode(false, -1, 0.02), episode(false, -1, 0.06)});
  EXPECT_DOUBLE_EQ(s.never_held_median_reach_m, 0.04);  // an even count: the middle two
  s = SummariseEval({episode(true, 50, 0.01)});
  EXPECT_EQ(s.never_held_median_reach_m, -1);
  EXPECT_EQ(EvalMarkdown(s).find("came within"), std::string::npos);
}

TEST(EvalSummary, ParsesTheSimulatorsEpisodeLines) {
  EvalEpisode e;
  ASSERT_TRUE(ParseEpisodeLine(
      "episode robot r1 task pencil_case setting background seed 1003 success 1 steps 212 "
      "reason success grasp_step 88 reach_m 0.0123 reach_arm left scene_arm left state_hash 3fa2",
      &e));
  EXPECT_EQ(e.task, "pencil_case");
  EXPECT_EQ(e.setting, "background");
  EXPECT_EQ(e.seed, 1003u);
  EXPECT_TRUE(e.success);
  EXPECT_EQ(e.steps, 212);
  EXPECT_EQ(e.grasp_step, 88);
  EXPECT_DOUBLE_EQ(e.reach_m, 0.0123);
  ASSERT_TRUE(ParseEpisodeLine(
      "episode robot r1 task book setting standard seed 4 success 0 steps 9 reason step_limit",
      &e));
  EXPECT_EQ(e.grasp_step, -1);  // a simulator that does not say
  EXPECT_EQ(e.reach_m, -1);
  EXPECT_EQ(e.takeovers, 0);
  ASSERT_TRUE(ParseEpisodeLine(
      "episode robot r1 task book setting standard seed 4 success 0 steps 9 reason step_limit "
      "takeovers 3 takeover_successes 2 takeovers_unplanned 1",
      &e));
  EXPECT_EQ(e.takeovers, 3);
  EXPECT_EQ(e.takeover_successes, 2);
  EXPECT_FALSE(ParseEpisodeLine("episode robot r1 task eraser", &e));
  EXPECT_FALSE(
      ParseEpisodeLine("result robot r1 task eraser setting a seed 1 success 1 steps 2 "
                       "reason x",
                       &e));
}

TEST(EvalSummary, CountsRefusalsFromTheServicesStopLineOnly) {
  // A rejection line says "rejected" too; only the stop line's count is the total.
  const std::string log =
      "robot r1 chunk rejected: jump: joint 3 moves 0.41 rad\n"
      "robot r1 chunk rejected: jump: joint 2 moves 0.38 rad\n"
      "wla3-policy stopped: observations 40 chunks 38 rejected 2 bad_observations 0 robots 1\n";
  EXPECT_EQ(ParseRejectedChunks(log), 2);
  EXPECT_EQ(ParseRejectedChunks("wla3-policy stopped: observations 4 chunks 4 rejected 0 "
                                "bad_observations 0 robots 1\n"),
            0);
  EXPECT_EQ(ParseRejectedChunks("robot r1 chunk rejected: jump\n"), -1);  // no stop line
}

TEST(EvalSummary, TheBestCandidateIsTheHighestAndTheLaterOnATie) {
  EXPECT_EQ(BestCandidate({0.1, 0.3, 0.2}), 1u);
  EXPECT_EQ(BestCandidate({0.3, 0.1, 0.3}), 2u);
  EXPECT_EQ(BestCandidate({0.0, 0.0, 0.0}), 2u);
  EXPECT_EQ(BestCandidate({0.5}), 0u);
}

TEST(EvalSummary, WritesAPngBarChart) {
  testing::TempDir dir("eval-png");
  const EvalSummary s =
      SummariseEval({{"book", "standard", 0, true, 1, ""}, {"trash", "standard", 0, false, 1, ""}});
  ASSERT_TRUE(WriteEvalChart(s, dir.File("c.png")).ok());
  std::ifstream f(dir.File("c.png"), std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 100u);
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_NE(bytes.find("IHDR"), std::string::npos);
  EXPECT_EQ(bytes.substr(bytes.size() - 8, 4), "IEND");
  // Drawn by gnuplot from the table: the tasks name the groups, the values label the bars.
  std::ifstream dat(dir.File("c.dat"));
  const std::string table((std::istreambuf_iterator<char>(dat)), std::istreambuf_iterator<char>());
  EXPECT_EQ(table, "group standard\nbook 100\ntrash 0\nmacro 50\n");
  std::ifstream gp(dir.File("c.gp"));
  const std::string script((std::istreambuf_iterator<char>(gp)), std::istreambuf_iterator<char>());
  EXPECT_NE(script.find("xtic(1)"), std::string::npos) << script;
  EXPECT_NE(script.find("with labels"), std::string::npos) << script;
  EXPECT_NE(script.find("macro over tasks 50.0 %"), std::string::npos) << script;
}

TEST(EvalStage, RunsSeededEpisodesThroughTheDdsLoopAndWritesTheReport) {
  testing::TempDir dir("eval-stage");
  const jobs::StageSchema* schema = jobs::FindStageSchema("eval");
  ASSERT_NE(schema, nullptr);
  jobs::StageOptions o;
  for (const jobs::OptionSchema& opt : schema->options) o.Set(opt.name, opt.DefaultFor("tiny"));
  o.Set("policy", std::string("zero"));
  o.Set("tasks", std::string("eraser,trash"));
  o.Set("settings", std::string("standard"));
  o.Set("episodes", int64_t{2});
  o.Set("max_steps", int64_t{20});
  o.Set("fit_episodes", int64_t{1});  // one more per task on training seed 0
  ::setenv("WLA3_BIN_DIR", testing::BinDir().c_str(), 1);
  auto stage = StageRegistry::Builtin().Create("eval");
  ASSERT_TRUE(stage.ok()) << stage.status().ToString();
  testing::RecordingReporter reporter;
  CancellationToken cancel;
  StageContext ctx;
  ctx.attempt.job_id = "job-eval";
  ctx.attempt.attempt_id = "job-eval.s0.a0";
  ctx.attempt.stage_kind = "eval";
  ctx.attempt.artifact_dir = dir.path();
  ctx.options = o;
  ctx.reporter = &reporter;
  ctx.cancel = &cancel;
  Expected<std::string> row = (*stage)->Run(ctx);
  ASSERT_TRUE(row.ok()) << row.status().ToString();
  const nlohmann::json r = nlohmann::json::parse(*row);
  EXPECT_EQ(r["episodes"], 4);  // the unseen seeds only
  EXPECT_EQ(r["fit_macro_pct"], 0.0);
  // The zero-compute policy holds the robot still: no task can succeed.
  EXPECT_EQ(r["successes"], 0);
  EXPECT_EQ(r["macro_pct"], 0.0);
  EXPECT_TRUE(r.contains("eraser_pct") && r.contains("trash_pct") && r.contains("standard_pct"));
  for (const char* f : {"report.json", "report.md", "report.png", "rank-0/episodes.json"})
    EXPECT_TRUE(std::filesystem::exists(dir.File(f))) << f;
  std::ifstream jf(dir.File("report.json"));
  const nlohmann::json report = nlohmann::json::parse(jf);
  EXPECT_EQ(report["episode_list"].size(), 6u);
  std::set<uint64_t> seeds, fit_seeds;
  for (const auto& e : report["episode_list"]) {
    (e["fit"].get<bool>() ? fit_seeds : seeds).insert(e["seed"].get<uint64_t>());
    EXPECT_EQ(e["steps"], 20);
    EXPECT_EQ(e["reason"], "step_limit");
    EXPECT_EQ(e["grasp_step"], -1);  // a robot held still never holds the object
  }
  EXPECT_EQ(report["grasped"], 0);
  EXPECT_EQ(seeds, (std::set<uint64_t>{1000, 1001}));
  EXPECT_EQ(fit_seeds, (std::set<uint64_t>{0}));
  ASSERT_TRUE(report.contains("fit"));
  EXPECT_EQ(report["fit"]["episodes"], 2);
  EXPECT_EQ(report["fit"]["seeds"], nlohmann::json::array({0, 0}));
  EXPECT_EQ(report["fit"]["per_task"].size(), 2u);
  EXPECT_EQ(report["episodes"], 4);
  // The zero-compute policy's holds pass every output check.
  EXPECT_EQ(report["chunks_rejected"], 0);
  std::ifstream mf(dir.File("report.md"));
  const std::string md((std::istreambuf_iterator<char>(mf)), std::istreambuf_iterator<char>());
  EXPECT_NE(md.find("Fit: success rate (%) on the training seeds 0–0"), std::string::npos) << md;
  // Its metric history: a row per episode, the unseen seeds first, then the fit.
  {
    std::ifstream rows(dir.File("metrics.jsonl"));
    std::vector<nlohmann::json> history;
    for (std::string line; std::getline(rows, line);)
      history.push_back(nlohmann::json::parse(line));
    ASSERT_EQ(history.size(), 6u);
    EXPECT_EQ(history[0]["step"], 1);
    EXPECT_EQ(history[0]["task"], "eraser");
    EXPECT_EQ(history[0]["seed"], 1000);
    EXPECT_FALSE(history[0]["fit"].get<bool>());
    EXPECT_TRUE(history[5]["fit"].get<bool>());
    EXPECT_EQ(history[5]["steps"], 20);
  }
  // One rollout video per task x setting (option videos: 1), of the unseen seeds only,
  // linked from the report, and one that the browser plays.
  ASSERT_EQ(report["videos"].size(), 2u) << report["videos"].dump();
  for (const auto& v : report["videos"]) {
    EXPECT_EQ(v["seed"], 1000);
    EXPECT_TRUE(std::filesystem::exists(dir.File(v["file"].get<std::string>()))) << v.dump();
    EXPECT_NE(md.find("(" + v["file"].get<std::string>() + ")"), std::string::npos) << md;
  }
  EXPECT_EQ(report["videos"][0]["file"], "videos/eraser_standard_1000.mp4");
  EXPECT_NE(md.find("Rollout videos"), std::string::npos) << md;
  EXPECT_EQ(std::distance(std::filesystem::directory_iterator(dir.File("videos")),
                          std::filesystem::directory_iterator()),
            2);  // no fit episode, nothing half-written
  auto duration = testing::VideoDurationInChromium(dir.File("videos/eraser_standard_1000.mp4"),
                                                   dir.File("web"));
  ASSERT_TRUE(duration.ok()) << duration.status().ToString();
  // 20 control steps and a second on the outcome, at 30 frames per second.
  EXPECT_NEAR(*duration, (1 + 20 + 30) / 30.0, 0.1);
  EXPECT_EQ(reporter.last_step, 6);
  EXPECT_EQ(reporter.last_total, 6);
  bool table_logged = false;
  for (const auto& l : reporter.lines)
    table_logged |= l.find("**0.0** (macro)") != std::string::npos;
  EXPECT_TRUE(table_logged);
}

// Options of the eval stage with the schema's defaults and a short episode.
jobs::StageOptions ShortEval() {
  const jobs::StageSchema* schema = jobs::FindStageSchema("eval");
  jobs::StageOptions o;
  for (const jobs::OptionSchema& opt : schema->options) o.Set(opt.name, opt.DefaultFor("tiny"));
  o.Set("tasks", std::string("eraser"));
  o.Set("settings", std::string("standard"));
  o.Set("episodes", int64_t{1});
  o.Set("max_steps", int64_t{10});
  ::setenv("WLA3_BIN_DIR", testing::BinDir().c_str(), 1);
  return o;
}

Expected<std::string> RunEval(const std::string& dir, const jobs::StageOptions& o,
                              testing::RecordingReporter* reporter) {
  auto stage = StageRegistry::Builtin().Create("eval");
  if (!stage.ok()) return stage.status();
  CancellationToken cancel;
  StageContext ctx;
  ctx.attempt.job_id = "job-select";
  ctx.attempt.attempt_id = "job-select.s0.a0";
  ctx.attempt.stage_kind = "eval";
  ctx.attempt.artifact_dir = dir;
  ctx.options = o;
  ctx.reporter = reporter;
  ctx.cancel = &cancel;
  return (*stage)->Run(ctx);
}

// The observations the robot of an eval sent: its run log's counter line.
int64_t RobotObservations(const std::string& dir) {
  std::ifstream f(dir + "/rank-0/run-0-eraser-standard.log");
  const std::string log((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const size_t at = log.find("observations=");
  return at == std::string::npos ? -1 : std::stoll(log.substr(at + 13));
}

// The progress line's successes are the stage's running total over its cells (a user
// watching a long eval reads them as such), and success_rate is that over the episodes
// done; the scripted expert succeeds, so two one-episode cells tell a total from the
// last cell's count.
TEST(EvalStage, ProgressCountsSuccessesOverEveryCellSoFar) {
  testing::TempDir dir("eval-progress");
  jobs::StageOptions o = ShortEval();
  o.Set("policy", std::string("expert"));
  o.Set("tasks", std::string("eraser,charger"));
  o.Set("max_steps", int64_t{400});
  o.Set("fit_episodes", int64_t{0});
  o.Set("videos", int64_t{0});
  testing::RecordingReporter reporter;
  Expected<std::string> row = RunEval(dir.path(), o, &reporter);
  ASSERT_TRUE(row.ok()) << row.status().ToString();
  const nlohmann::json r = nlohmann::json::parse(*row);
  ASSERT_GE(r["successes"].get<int>(), 1) << *row;
  EXPECT_EQ(reporter.last_step, 2);
  EXPECT_EQ(reporter.last_metrics.at("successes"), r["successes"].get<double>()) << *row;
  EXPECT_DOUBLE_EQ(reporter.last_metrics.at("success_rate"), r["successes"].get<double>() / 2);
}

// `refill` and `blend` reach the robot: in lockstep, refill 1 asks for a chunk at every
// control step, the default 0.5 about once per half chunk; an unknown blend is refused by
// the schema before anything runs.
TEST(EvalStage, RefillSetsHowOftenTheRobotAsksForAChunk) {
  testing::TempDir half("eval-refill-half"), every("eval-refill-every");
  jobs::StageOptions o = ShortEval();
  o.Set("policy", std::string("zero"));
  o.Set("lockstep", true);
  o.Set("max_steps", int64_t{40});
  testing::RecordingReporter r1, r2;
  ASSERT_TRUE(RunEval(half.path(), o, &r1).ok());
  o.Set("refill", 1.0);
  o.Set("blend", std::string("average"));
  ASSERT_TRUE(RunEval(every.path(), o, &r2).ok());
  // 40 steps of 30-row chunks, a request below 15 queued rows: steps 0, 16 and 32.
  EXPECT_EQ(RobotObservations(half.path()), 3);
  // One request per step, answered one step later: steps 0, 1, ... 39.
  EXPECT_EQ(RobotObservations(every.path()), 40);
  const jobs::StageSchema* schema = jobs::FindStageSchema("eval");
  for (const jobs::OptionSchema& opt : schema->options)
    if (opt.name == "blend") {
      EXPECT_FALSE(opt.Check(std::string("averaged")).ok());
      EXPECT_TRUE(opt.Check(std::string("latest")).ok());
    }
}

// Checkpoint selection with real gpm_post checkpoints (untrained, so every candidate
// scores 0 and the tie goes to the final one): every candidate runs on the validation
// seeds through its own policy service, and the report names the selected checkpoint.
TEST(EvalStage, SelectsACheckpointOnValidationSeedsBeforeTheEvaluation) {
  testing::TempDir dir("eval-select");
  const std::string post = dir.File("post");
  std::vector<std::string> files = {post + "/checkpoints/step-1/gpm_post.ckpt",
                                    post + "/checkpoints/step-2/gpm_post.ckpt",
                                    post + "/gpm_post.ckpt"};
  for (size_t i = 0; i < files.size(); ++i) {
    std::filesystem::create_directories(std::filesystem::path(files[i]).parent_path());
    auto made = testing::RunProcess(
        testing::Command(testing::BinDir() + "/wla3_make_gpm_checkpoint",
                         {"--preset", "tiny", "--out", files[i], "--seed", std::to_string(i + 1)}),
        Deadline::InMillis(60000));
    ASSERT_TRUE(made.ok());
    ASSERT_EQ(made->exit_code, 0) << made->output;
  }
  std::filesystem::create_directories(post + "/checkpoints/step-3");  // no checkpoint: skipped
  jobs::StageOptions o = ShortEval();
  o.Set("policy", std::string("gpm"));
  o.Set("checkpoint", files[2]);
  o.Set("select_from", post + "/checkpoints");
  o.Set("select_episodes", int64_t{1});
  testing::RecordingReporter reporter;
  Expected<std::string> row = RunEval(dir.File("eval"), o, &reporter);
  ASSERT_TRUE(row.ok()) << row.status().ToString();
  EXPECT_EQ(nlohmann::json::parse(*row)["selected_step"], nullptr);  // the final one
  std::ifstream jf(dir.File("eval/report.json"));
  const nlohmann::json report = nlohmann::json::parse(jf);
  ASSERT_TRUE(report.contains("selection")) << report.dump(1);
  const nlohmann::json& sel = report["selection"];
  ASSERT_EQ(sel["candidates"].size(), 3u);
  EXPECT_EQ(sel["candidates"][0]["step"], 1);
  EXPECT_EQ(sel["candidates"][1]["step"], 2);
  EXPECT_EQ(sel["candidates"][2]["step"], nullptr);
  for (const auto& c : sel["candidates"]) EXPECT_EQ(c["episodes"], 1);
  EXPECT_EQ(sel["seeds"], nlohmann::json::array({500, 500}));
  EXPECT_EQ(sel["selected"], files[2]);
  EXPECT_EQ(report["checkpoint"], files[2]);
  EXPECT_EQ(report["episodes"], 1);  // the evaluation itself, validation episodes apart
  EXPECT_EQ(report["episode_list"][0]["seed"], 1000);
  EXPECT_TRUE(std::filesystem::exists(dir.File("eval/select.json")));
  EXPECT_EQ(reporter.last_total, 4);  // 3 candidates x 1 task, then 1 evaluation episode
  std::ifstream mf(dir.File("eval/report.md"));
  const std::string md((std::istreambuf_iterator<char>(mf)), std::istreambuf_iterator<char>());
  EXPECT_NE(md.find("Checkpoint selected on validation seeds 500–500"), std::string::npos) << md;
  EXPECT_NE(md.find("| final | 0.0 | **selected** |"), std::string::npos) << md;
}

// DAgger data: with takeover_steps the fit cells' robots record the scripted expert
// finishing each episode from the zero policy's state at those steps (the unseen cells
// record nothing), report.json counts them, and the folder is episodes a gpm_post reads.
// Without lockstep or fit cells, or with a step that is not one, the stage refuses.
TEST(EvalStage, TakeoverStepsRecordTheExpertFinishingTheFitEpisodes) {
  testing::TempDir dir("eval-takeover");
  jobs::StageOptions o = ShortEval();
  o.Set("policy", std::string("zero"));
  o.Set("lockstep", true);
  o.Set("max_steps", int64_t{50});
  o.Set("fit_episodes", int64_t{1});
  o.Set("takeover_steps", std::string("25"));
  testing::RecordingReporter reporter;
  Expected<std::string> row = RunEval(dir.path(), o, &reporter);
  ASSERT_TRUE(row.ok()) << row.status().ToString();
  std::ifstream f(dir.File("report.json"));
  const nlohmann::json report = nlohmann::json::parse(f);
  ASSERT_TRUE(report.contains("takeover")) << report.dump();
  EXPECT_EQ(report["takeover"]["recordings"], 1);
  EXPECT_EQ(report["takeover"]["successful"], 1);
  EXPECT_EQ(report["takeover"]["steps"], nlohmann::json::array({25}));
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir.File("takeover")))
    files.push_back(e.path().filename().string());
  EXPECT_EQ(files, std::vector<std::string>{"eraser_standard_g1_0_t25.h5"});
  auto r = data::EpisodeReader::Open(dir.File("takeover/eraser_standard_g1_0_t25.h5"));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->attributes().takeover_step, 25);
  EXPECT_TRUE(r->attributes().success);
  EXPECT_EQ(r->attributes().seed, 0);

  o.Set("lockstep", false);
  row = RunEval(dir.File("unpaced"), o, &reporter);
  ASSERT_FALSE(row.ok());
  EXPECT_NE(row.status().message().find("lockstep"), std::string::npos) << row.status().ToString();
  o.Set("lockstep", true);
  o.Set("fit_episodes", int64_t{0});
  row = RunEval(dir.File("nofit"), o, &reporter);
  ASSERT_FALSE(row.ok());
  EXPECT_NE(row.status().message().find("fit_episodes"), std::string::npos);
  o.Set("fit_episodes", int64_t{1});
  o.Set("takeover_steps", std::string("25,x"));
  row = RunEval(dir.File("bad"), o, &reporter);
  ASSERT_FALSE(row.ok());
  EXPECT_NE(row.status().message().find("'x'"), std::string::npos) << row.status().ToString();
}

TEST(EvalStage, RefusesValidationSeedsThatOverlapTheEvaluationOrAMissingFolder) {
  testing::TempDir dir("eval-select-bad");
  jobs::StageOptions o = ShortEval();
  o.Set("policy", std::string("gpm"));
  o.Set("checkpoint", dir.File("gpm_post.ckpt"));
  o.Set("select_from", dir.File("checkpoints"));
  o.Set("select_seed", int64_t{1000});
  testing::RecordingReporter reporter;
  Expected<std::string> row = RunEval(dir.File("eval"), o, &reporter);
  ASSERT_FALSE(row.ok());
  EXPECT_EQ(row.status().code(), Code::kInvalidArgument);
  EXPECT_NE(row.status().message().find("validation seeds 1000–1002"), std::string::npos)
      << row.status().ToString();
  o.Set("select_seed", int64_t{500});
  row = RunEval(dir.File("eval"), o, &reporter);
  ASSERT_FALSE(row.ok());
  EXPECT_NE(row.status().message().find("is not a folder"), std::string::npos)
      << row.status().ToString();
  o.Set("policy", std::string("zero"));
  row = RunEval(dir.File("eval"), o, &reporter);
  ASSERT_FALSE(row.ok());
  EXPECT_NE(row.status().message().find("select_from needs policy gpm"), std::string::npos);
}

}  // namespace
}  // namespace wla3::stages
