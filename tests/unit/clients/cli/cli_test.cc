#include "wla3/cli/cli.h"
#include "wla3/cli/security_command.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "wla3/testing/gate_stage.h"
#include "wla3/testing/in_process_cluster.h"
#include "wla3/testing/support.h"

namespace wla3::cli {
namespace {

TEST(RenderTable, AlignsColumnsUnderUpperCaseHeaders) {
  std::string t = RenderTable({"id", "state"}, {{"w1", "idle"}, {"worker-22", "busy"}});
  EXPECT_EQ(t, "ID         STATE\nw1         idle\nworker-22  busy\n");
}

TEST(ProgressBar, FillsInProportion) {
  EXPECT_EQ(ProgressBar(0, 10, 10), "[----------]");
  EXPECT_EQ(ProgressBar(5, 10, 10), "[#####-----]");
  EXPECT_EQ(ProgressBar(12, 10, 4), "[####]");
  EXPECT_EQ(ProgressBar(3, 0, 4), "[----]");
}

TEST(FormatNumber, ShowsWholeNumbersWholeAndOthersToFourSignificantDigits) {
  EXPECT_EQ(FormatNumber(59695.0), "59695");
  EXPECT_EQ(FormatNumber(0.00042137), "0.0004214");
  EXPECT_EQ(FormatNumber(2.5e-5), "2.5e-05");
  EXPECT_EQ(FormatNumber(1234.567), "1235");
  EXPECT_EQ(FormatNumber(0.519), "0.519");
  EXPECT_EQ(FormatNumber(-3.14159), "-3.142");
  EXPECT_EQ(FormatNumber(std::nan("")), "nan");
}

TEST(FitToWidth, CutsLongLinesSoARedrawNeverWraps) {
  EXPECT_EQ(FitToWidth("job-1 stage 1/7", 40), "job-1 stage 1/7");
  EXPECT_EQ(FitToWidth("job-1 stage 1/7 record", 12), "job-1 sta...");
  EXPECT_EQ(FitToWidth("abcdef", 0), "abcdef");
}

TEST(PlanPlotPanels, GroupsLossesTimingsAndRatesAndDrawsEveryOtherMetricAlone) {
  const std::vector<PlotPanel> p =
      PlanPlotPanels({"comm_ms", "compute_ms", "ema_rob", "episodes", "grad_norm", "loss_obj",
                      "loss_rob", "lr", "samples_per_s", "skipped", "time_ms", "world"});
  std::vector<std::string> titles;
  for (const PlotPanel& panel : p) titles.push_back(panel.title);
  EXPECT_EQ(titles,
            (std::vector<std::string>{"losses", "EMA normalisers", "learning rate", "gradient norm",
                                      "time per step", "throughput", "membership", "episodes"}));
  EXPECT_EQ(p[0].metrics, (std::vector<std::string>{"loss_obj", "loss_rob"}));
  EXPECT_TRUE(p[0].log_candidate);
  EXPECT_EQ(p[4].metrics, (std::vector<std::string>{"comm_ms", "compute_ms"}));
  EXPECT_EQ(p[4].ylabel, "ms");
  EXPECT_TRUE(PlanPlotPanels({"skipped", "time_ms"}).empty());
}

// The protection the governance gives the collective's topics: "METADATA/DATA".
std::string CollectiveProtection(const std::string& governance) {
  const size_t rule = governance.find("<topic_expression>wla3c");
  if (rule == std::string::npos) return "no rule";
  auto kind = [&](const std::string& tag) {
    const size_t at = governance.find("<" + tag + ">", rule) + tag.size() + 2;
    return governance.substr(at, governance.find('<', at) - at);
  };
  return kind("metadata_protection_kind") + "/" + kind("data_protection_kind");
}

TEST(GovernanceXml, SignsTheCollectiveByDefaultAndEncryptsItOnRequest) {
  EXPECT_EQ(CollectiveProtection(cli::GovernanceXml()), "SIGN/NONE");
  EXPECT_EQ(CollectiveProtection(cli::GovernanceXml(/*encrypt_collective=*/true)),
            "ENCRYPT/ENCRYPT");
  // Every other topic is encrypted either way.
  for (bool encrypt : {false, true}) {
    const std::string g = cli::GovernanceXml(encrypt);
    const size_t rest = g.find("<topic_expression>*</topic_expression>");
    ASSERT_NE(rest, std::string::npos);
    EXPECT_NE(g.find("<data_protection_kind>ENCRYPT</data_protection_kind>", rest),
              std::string::npos);
  }
}

TEST(ExitCodeFor, SaysHowACommandEnded) {
  EXPECT_EQ(ExitCodeFor(Status::Ok()), kExitOk);
  EXPECT_EQ(ExitCodeFor(Status::Unavailable("x")), kExitUnavailable);
  EXPECT_EQ(ExitCodeFor(Status::Timeout("x")), kExitUnavailable);
  EXPECT_EQ(ExitCodeFor(Status::InvalidArgument("x")), kExitRefused);
  EXPECT_EQ(ExitCodeFor(Status::NotFound("x")), kExitRefused);
  EXPECT_EQ(ExitCodeFor(Status::Internal("x")), kExitInternal);
}

TEST(Validate, SaysWhatTheSpecRunsOrWhereItIsWrongWithoutACoordinator) {
  testing::TempDir dir;
  const std::string good = dir.File("good.yaml"), bad = dir.File("bad.yaml");
  std::ofstream(good) << "version: 1\nname: crop\nseed: 7\npipeline:\n"
                         "  - stage: gpm_mid\n    world_size: {min: 1, max: 2}\n"
                         "    options: {variant: baseline, head_crop: \"0.1,0.3,0.9,0.75\"}\n";
  std::ofstream(bad) << "version: 1\nname: crop\npipeline:\n"
                        "  - stage: gpm_mid\n    options: {head_crop: \"0.1,0.3,1.5\"}\n";
  std::ostringstream out, err;
  EXPECT_EQ(Validate(good, {}, /*json=*/false, out, err), kExitOk) << err.str();
  EXPECT_NE(out.str().find("valid job 'crop', preset tiny, seed 7, 1 stage"), std::string::npos)
      << out.str();
  EXPECT_NE(out.str().find("gpm_mid  gpm_mid  1..2"), std::string::npos) << out.str();
  out.str("");
  EXPECT_EQ(Validate(good, {}, /*json=*/true, out, err), kExitOk);
  const auto j = nlohmann::json::parse(out.str());
  EXPECT_TRUE(j.at("valid").get<bool>());
  EXPECT_EQ(j.at("stages").at(0).at("world_size").at("max"), 2);
  // The error submit would give, with the file, line and column, and exit code 4.
  err.str("");
  EXPECT_EQ(Validate(bad, {}, false, out, err), kExitRefused);
  EXPECT_NE(err.str().find("bad.yaml:5:"), std::string::npos) << err.str();
  EXPECT_NE(err.str().find("head_crop: '0.1,0.3,1.5' is not allowed"), std::string::npos)
      << err.str();
  err.str("");
  EXPECT_EQ(Validate(dir.File("missing.yaml"), {}, false, out, err), kExitRefused);
  EXPECT_NE(err.str().find("cannot open the job spec"), std::string::npos);
}

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    gate_ = std::make_shared<testing::GateState>();
    testing::RegisterGateStage(reg_, "doctor", gate_);
    testing::InProcessCluster::Options o;
    o.db_path = dir_.File("jobs.db");
    o.artifact_dir = dir_.File("art");
    o.registry = &reg_;
    cluster_ = std::make_unique<testing::InProcessCluster>(o);
    ASSERT_TRUE(cluster_->StartCoordinator().ok());
    ASSERT_TRUE(cluster_->AddWorker("w1").ok());
  }
  std::string WriteSpec(const std::string& text) {
    std::string path = dir_.File("spec.yaml");
    std::ofstream(path) << text;
    return path;
  }
  testing::TempDir dir_;
  std::shared_ptr<testing::GateState> gate_;
  stages::StageRegistry reg_;
  std::unique_ptr<testing::InProcessCluster> cluster_;
  std::ostringstream out_, err_;
};

TEST_F(CliTest, LogsFollowShowsEventsAsTheyComeUntilTheJobEndsWithItsOutcome) {
  Cli cli(cluster_->client(), {}, out_, err_);
  ASSERT_EQ(cli.Submit(WriteSpec("version: 1\nname: t\npipeline:\n  - stage: doctor\n")), kExitOk);
  std::thread release([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
    gate_->Release();
  });
  out_.str("");
  const int rc = cli.Logs("job-1", /*follow=*/true, /*follow_period_ms=*/50);
  release.join();
  EXPECT_EQ(rc, kExitOk) << err_.str();
  const std::string text = out_.str();
  // Every event once, in order: the submission before the attempt, the end last.
  const size_t submitted = text.find("Z  submitted "), started = text.find("Z  attempt_started");
  ASSERT_NE(submitted, std::string::npos) << text;
  ASSERT_NE(started, std::string::npos) << text;
  EXPECT_LT(submitted, started);
  EXPECT_EQ(text.find("Z  submitted ", submitted + 1), std::string::npos) << text;
  EXPECT_NE(text.find("succeeded", started), std::string::npos) << text;
  // A job that does not exist is refused at once, not followed.
  err_.str("");
  EXPECT_EQ(cli.Logs("job-9", true, 50), kExitRefused);
  EXPECT_NE(err_.str().find("job-9"), std::string::npos) << err_.str();
}

TEST_F(CliTest, SubmitPrintsTheIdAndWatchExitsZeroWithTheResult) {
  Cli cli(cluster_->client(), {}, out_, err_);
  ASSERT_EQ(cli.Submit(WriteSpec("version: 1\nname: t\npipeline:\n  - stage: doctor\n")), kExitOk)
      << err_.str();
  std::string id = out_.str().substr(0, out_.str().find('\n'));
  EXPECT_EQ(id, "job-1");
  out_.str("");
  std::thread release([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    gate_->Release();
  });
  int rc = cli.Watch(id);
  release.join();
  EXPECT_EQ(rc, kExitOk) << err_.str();
  std::string o = out_.str();
  // Updates that arrive together are drawn once, so which steps show varies; the
  // running line and its bar do not.
  EXPECT_NE(o.find("job-1 t [running] stage 1/1 doctor"), std::string::npos) << o;
  EXPECT_NE(o.find("/10 round"), std::string::npos) << o;
  EXPECT_NE(o.find("job-1 succeeded"), std::string::npos) << o;
  EXPECT_NE(o.find("RANK  WORKER  RESUMED_FROM"), std::string::npos) << o;
}

TEST_F(CliTest, SetOverridesAreCheckedLikeTheSpecAndWaitEndsWithTheJobsOutcome) {
  const std::string spec =
      WriteSpec("version: 1\nname: t\nseed: 1\npipeline:\n  - stage: doctor\n");
  // Offline first: the override is in the job validate reads, and a bad one is refused
  // with the same exit code as a bad spec.
  ASSERT_EQ(Validate(spec, {"seed=9", "doctor.rounds=4"}, /*json=*/true, out_, err_), kExitOk)
      << err_.str();
  EXPECT_EQ(nlohmann::json::parse(out_.str()).at("seed"), 9);
  EXPECT_EQ(Validate(spec, {"doctor.rounds=0"}, false, out_, err_), kExitRefused);
  EXPECT_NE(err_.str().find("spec.yaml with --set"), std::string::npos) << err_.str();
  EXPECT_NE(err_.str().find("rounds"), std::string::npos) << err_.str();
  err_.str("");
  Cli cli(cluster_->client(), {}, out_, err_);
  EXPECT_EQ(cli.Submit(spec, {"train.steps=3"}), kExitRefused);
  EXPECT_NE(err_.str().find("no stage 'train' (its stages: 0 doctor)"), std::string::npos)
      << err_.str();
  // --wait: the job id, then the watch, and the exit code is the job's.
  out_.str("");
  std::thread release([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    gate_->Release();
  });
  const int rc = cli.Submit(spec, {"doctor.rounds=4"}, /*wait=*/true);
  release.join();
  EXPECT_EQ(rc, kExitOk) << err_.str();
  EXPECT_EQ(out_.str().substr(0, 6), "job-1\n");
  EXPECT_NE(out_.str().find("job-1 succeeded"), std::string::npos) << out_.str();
  gate_->fail = true;
  EXPECT_EQ(cli.Submit(spec, {"max_attempts=1"}, /*wait=*/true), kExitJobFailed);
}

TEST_F(CliTest, WatchExitCodeSaysFailedOrCancelled) {
  Cli cli(cluster_->client(), {}, out_, err_);
  gate_->fail = true;
  ASSERT_EQ(cli.Submit(WriteSpec("version: 1\nname: f\nmax_attempts: 1\npipeline:\n"
                                 "  - stage: doctor\n")),
            kExitOk);
  EXPECT_EQ(cli.Watch("job-1"), kExitJobFailed);
  gate_->fail = false;
  ASSERT_EQ(cli.Submit(WriteSpec("version: 1\nname: c\npipeline:\n  - stage: doctor\n")), kExitOk);
  std::thread cancel([&] {
    ASSERT_TRUE(cluster_->WaitForJobState("job-2", "running", Deadline::InMillis(5000)));
    std::ostringstream o, e;
    Cli other(cluster_->client(), {}, o, e);
    EXPECT_EQ(other.Cancel("job-2"), kExitOk) << e.str();
  });
  EXPECT_EQ(cli.Watch("job-2"), kExitJobCancelled);
  cancel.join();
}

TEST_F(CliTest, BadSpecIsRefusedLocallyWithItsLocation) {
  Cli cli(cluster_->client(), {}, out_, err_);
  std::string path = WriteSpec(
      "version: 1\nname: t\npipeline:\n  - stage: doctor\n    options:\n"
      "      gemm_n: 1\n");
  EXPECT_EQ(cli.Submit(path), kExitRefused);
  EXPECT_NE(err_.str().find(path + ":6:15: pipeline[0].options.gemm_n: 1 is out of range"),
            std::string::npos)
      << err_.str();
  EXPECT_EQ(cli.Submit(dir_.File("missing.yaml")), kExitRefused);
  EXPECT_EQ(cli.Watch("job-77"), kExitRefused);
  EXPECT_NE(err_.str().find("no job job-77"), std::string::npos) << err_.str();
}

TEST_F(CliTest, JsonOutputsParse) {
  CliOptions o;
  o.json = true;
  Cli cli(cluster_->client(), o, out_, err_);
  ASSERT_EQ(cli.Submit(WriteSpec("version: 1\nname: j\npipeline:\n  - stage: doctor\n")), kExitOk);
  EXPECT_EQ(nlohmann::json::parse(out_.str())["job_id"], "job-1");
  gate_->Release();
  ASSERT_TRUE(cluster_->WaitForJobState("job-1", "succeeded", Deadline::InMillis(5000)));
  for (int which = 0; which < 4; ++which) {
    out_.str("");
    int rc = which == 0   ? cli.Status("job-1")
             : which == 1 ? cli.Status("")
             : which == 2 ? cli.Workers()
                          : cli.Logs("job-1");
    ASSERT_EQ(rc, kExitOk) << err_.str();
    auto j = nlohmann::json::parse(out_.str(), nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << out_.str();
    if (which == 0) {
      EXPECT_EQ(j["state"], "succeeded");
    }
    if (which == 1) {
      EXPECT_EQ(j["jobs"].size(), 1u);
    }
    if (which == 2) {
      EXPECT_EQ(j["workers"][0]["id"], "w1");
    }
    if (which == 3) {
      EXPECT_EQ(j["events"][0]["kind"], "submitted");
    }
  }
  // --active leaves out the finished job; --limit keeps the newest.
  ASSERT_EQ(cli.Submit(WriteSpec("version: 1\nname: k\npipeline:\n  - stage: doctor\n")), kExitOk);
  ASSERT_TRUE(cluster_->WaitForJobState("job-2", "succeeded", Deadline::InMillis(5000)));
  for (const auto& [active, limit, ids] :
       {std::tuple{false, 0, std::vector<std::string>{"job-2", "job-1"}},
        std::tuple{false, 1, std::vector<std::string>{"job-2"}},
        std::tuple{true, 0, std::vector<std::string>{}}}) {
    out_.str("");
    ASSERT_EQ(cli.Status("", active, limit), kExitOk) << err_.str();
    std::vector<std::string> got;
    const auto listed = nlohmann::json::parse(out_.str());
    for (const auto& j : listed["jobs"]) got.push_back(j["id"]);
    EXPECT_EQ(got, ids) << active << " " << limit << out_.str();
  }
  out_.str("");
  EXPECT_EQ(cli.Watch("job-1"), kExitOk);
  std::string last = out_.str();
  last.pop_back();  // the final newline
  last = last.substr(last.rfind('\n') + 1);
  EXPECT_EQ(nlohmann::json::parse(last)["state"], "succeeded");
}

// The metric history the coordinator kept from rank 0's reports: the gate stage reports
// {"step": k} for its first 3 rounds and then waits, so the history holds round 3's row.
TEST_F(CliTest, MetricsShowsTheHistoryAsATableCsvOrJson) {
  Cli cli(cluster_->client(), {}, out_, err_);
  ASSERT_EQ(cli.Submit(WriteSpec("version: 1\nname: m\npipeline:\n  - stage: doctor\n"
                                 "    name: probe\n")),
            kExitOk);
  out_.str("");
  // Reports travel every 200 ms: wait (bounded) until round 3's has been kept.
  const Deadline bound = Deadline::InMillis(10000);
  while (out_.str().find("\n3  ") == std::string::npos && !bound.Expired()) {
    out_.str("");
    ASSERT_EQ(cli.Metrics("job-1", "", /*csv=*/false, 1000), kExitOk) << err_.str();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const std::string table = out_.str();
  EXPECT_NE(table.find("stage 0 probe (doctor, running): "), std::string::npos) << table;
  EXPECT_NE(table.find("ROUND  ELAPSED_S  STEP\n"), std::string::npos) << table;
  EXPECT_NE(table.find("\n3  "), std::string::npos) << table;
  gate_->Release();
  ASSERT_TRUE(cluster_->WaitForJobState("job-1", "succeeded", Deadline::InMillis(5000)));
  out_.str("");
  ASSERT_EQ(cli.Metrics("job-1", "probe", /*csv=*/true, 1000), kExitOk) << err_.str();
  const std::string csv = out_.str();
  EXPECT_EQ(csv.substr(0, csv.find('\n')), "stage,step,time_ms,step");
  EXPECT_NE(csv.find("\nprobe,3,"), std::string::npos) << csv;
  EXPECT_EQ(csv.substr(csv.size() - 2), "3\n") << csv;  // the metric column: 3
  out_.str("");
  CliOptions o;
  o.json = true;
  Cli json_cli(cluster_->client(), o, out_, err_);
  ASSERT_EQ(json_cli.Metrics("job-1", "0", false, 1000), kExitOk);
  const auto j = nlohmann::json::parse(out_.str());
  ASSERT_EQ(j["stages"].size(), 1u);
  EXPECT_EQ(j["stages"][0]["state"], "succeeded");
  EXPECT_EQ(j["stages"][0]["rows"].back()["metrics"]["step"], 3);
  // A stage the job does not have, by name or index, and a job that does not exist.
  err_.str("");
  EXPECT_EQ(cli.Metrics("job-1", "train", false, 1000), kExitRefused);
  EXPECT_NE(err_.str().find("has no stage named 'train' (its stages: probe)"), std::string::npos)
      << err_.str();
  EXPECT_EQ(cli.Metrics("job-1", "4", false, 1000), kExitRefused);
  EXPECT_EQ(cli.Metrics("job-9", "", false, 1000), kExitRefused);
}

TEST_F(CliTest, ArtifactsListsAndDownloadsAJobsFilesInChunksWithoutItsFilesystem) {
  Cli cli(cluster_->client(), {}, out_, err_);
  ASSERT_EQ(cli.Submit(WriteSpec("version: 1\nname: a\npipeline:\n  - stage: doctor\n")), kExitOk);
  gate_->Release();
  ASSERT_TRUE(cluster_->WaitForJobState("job-1", "succeeded", Deadline::InMillis(5000)));
  // What a stage wrote: a video bigger than one fetch, and a small report.
  const std::string stage = dir_.File("art/job-1/0-doctor");
  std::filesystem::create_directories(stage + "/videos");
  std::string video(3 * 256 * 1024 + 17, '\0');
  for (size_t i = 0; i < video.size(); ++i) video[i] = static_cast<char>((i * 7919) >> 3);
  std::ofstream(stage + "/videos/book_standard_1000.mp4", std::ios::binary) << video;
  std::ofstream(stage + "/report.md") << "| task |\n";
  out_.str("");
  ASSERT_EQ(cli.Artifacts("job-1", "", /*get=*/false, ""), kExitOk) << err_.str();
  EXPECT_NE(out_.str().find("0-doctor/videos/book_standard_1000.mp4  768.0 KiB"), std::string::npos)
      << out_.str();
  EXPECT_NE(out_.str().find("0-doctor/report.md"), std::string::npos) << out_.str();
  out_.str("");
  const std::string dl = dir_.File("dl");
  ASSERT_EQ(cli.Artifacts("job-1", "0-doctor/videos", /*get=*/true, dl), kExitOk) << err_.str();
  std::ifstream in(dl + "/0-doctor/videos/book_standard_1000.mp4", std::ios::binary);
  const std::string got((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(got.size(), video.size());
  EXPECT_TRUE(got == video);
  EXPECT_NE(out_.str().find("1 files, 768.0 KiB"), std::string::npos) << out_.str();
  EXPECT_FALSE(std::filesystem::exists(dl + "/0-doctor/report.md"));  // not under the path
  // Paths out of the job's folder, and nothing there, are refused with the reason.
  err_.str("");
  EXPECT_EQ(cli.Artifacts("job-1", "../../etc", true, dl), kExitRefused);
  EXPECT_NE(err_.str().find("'..' component"), std::string::npos) << err_.str();
  EXPECT_EQ(cli.Artifacts("job-1", "0-doctor/none", false, ""), kExitRefused);
  EXPECT_EQ(cli.Artifacts("job-7", "", false, ""), kExitRefused);
}

TEST_F(CliTest, PlotDrawsEachStagesHistoryAsAPngWithGnuplot) {
  Cli cli(cluster_->client(), {}, out_, err_);
  ASSERT_EQ(cli.Submit(WriteSpec("version: 1\nname: m\npipeline:\n  - stage: doctor\n"
                                 "    name: probe\n")),
            kExitOk);
  testing::TempDir dir("plot");
  // Reports travel every 200 ms: wait (bounded) until two rows exist to draw.
  const Deadline bound = Deadline::InMillis(10000);
  int rc = kExitRefused;
  while (rc != kExitOk && !bound.Expired()) {
    out_.str("");
    err_.str("");
    rc = cli.Plot("job-1", "probe", dir.path() + "/curves", 1000);
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_EQ(rc, kExitOk) << err_.str();
  const std::string png = dir.path() + "/curves/0-probe.png";
  EXPECT_NE(out_.str().find(png + ": "), std::string::npos) << out_.str();
  std::ifstream f(png, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  ASSERT_GT(bytes.size(), 2000u) << "a drawn figure, not an empty image";
  EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  // The script labels the axes with the stage's unit and names the curve.
  std::ifstream gp(dir.path() + "/curves/0-probe.gp");
  const std::string script((std::istreambuf_iterator<char>(gp)), std::istreambuf_iterator<char>());
  EXPECT_NE(script.find("set xlabel 'round'"), std::string::npos) << script;
  EXPECT_NE(script.find("title 'step'"), std::string::npos) << script;
  EXPECT_NE(script.find("job-1  stage 0 probe (doctor, running)"), std::string::npos) << script;
  gate_->Release();
  ASSERT_TRUE(cluster_->WaitForJobState("job-1", "succeeded", Deadline::InMillis(5000)));
  // A stage the job does not have; and no gnuplot on PATH says what to install.
  EXPECT_EQ(cli.Plot("job-1", "train", dir.path(), 1000), kExitRefused);
  const char* path = std::getenv("PATH");
  const std::string saved = path ? path : "";
  ::setenv("PATH", dir.path().c_str(), 1);
  err_.str("");
  EXPECT_EQ(cli.Plot("job-1", "", dir.path(), 1000), kExitInternal);
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_NE(err_.str().find("apt-get install gnuplot-nox"), std::string::npos) << err_.str();
}

TEST_F(CliTest, NoCoordinatorIsExitThreeWithAClearMessage) {
  cluster_->StopCoordinator();
  Cli cli(cluster_->client(), {}, out_, err_);
  EXPECT_EQ(cli.Workers(), kExitUnavailable);
  EXPECT_NE(err_.str().find("no coordinator reachable"), std::string::npos) << err_.str();
}

}  // namespace
}  // namespace wla3::cli
