// What a user watches, from real processes on a private DDS domain: the coordinator's
// Prometheus /metrics and JSON API while a training job runs, its dashboard loaded in
// headless Chromium, and the policy service's /metrics while it answers observations.
// Every /metrics page is parsed by the prometheus_client library's parser
// (parse_prometheus.py), not by wla3's own code.
#include <gtest/gtest.h>
#include <httplib.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "dds_probe.h"
#include "wla3/common/child_process.h"
#include "wla3/testing/browser.h"
#include "wla3/testing/process_cluster.h"
#include "wla3/testing/support.h"

namespace wla3::testing {
namespace {

using nlohmann::json;

// GET `path` from "http://HOST:PORT"; status -1 when the server did not answer.
std::pair<int, std::string> Get(const std::string& base, const std::string& path) {
  httplib::Client client(base);
  client.set_connection_timeout(5);
  client.set_read_timeout(10);
  auto r = client.Get(path.c_str());
  if (!r) return {-1, ""};
  return {r->status, r->body};
}

// The page parsed by prometheus_client: {family: {type, samples: [...]}}.
json ParsePrometheus(const std::string& page, const TempDir& dir) {
  const std::string in = dir.File("metrics.txt");
  std::ofstream(in) << page;
  ProcessOptions p = Command("/bin/sh", {"-c", "/usr/bin/python3 " + RepoDir() +
                                                   "/tests/integration/observe/"
                                                   "parse_prometheus.py < " +
                                                   in});
  auto r = RunProcess(p, Deadline::InMillis(30000));
  EXPECT_TRUE(r.ok() && r->exit_code == 0) << (r.ok() ? r->output : r.status().ToString());
  if (!r.ok() || r->exit_code != 0) return json::object();
  return json::parse(r->output);
}

// The value of the sample `name` whose labels include `labels`; NaN when none matches.
double SampleValue(const json& families, const std::string& family, const std::string& name,
                   const json& labels) {
  if (!families.contains(family)) return NAN;
  for (const json& s : families[family]["samples"]) {
    if (s["name"] != name) continue;
    bool match = true;
    for (const auto& [k, v] : labels.items()) match &= s["labels"].value(k, "") == v;
    if (match) return s["value"].is_null() ? NAN : s["value"].get<double>();
  }
  return NAN;
}

// A histogram's buckets never decrease and its +Inf bucket equals its _count.
void ExpectHistogramConsistent(const json& families, const std::string& family) {
  ASSERT_TRUE(families.contains(family)) << family;
  EXPECT_EQ(families[family]["type"], "histogram");
  double last = 0, inf = NAN, count = NAN;
  for (const json& s : families[family]["samples"]) {
    if (s["name"] == family + "_bucket") {
      EXPECT_GE(s["value"].get<double>(), last) << "bucket le=" << s["labels"]["le"];
      last = s["value"].get<double>();
      if (s["labels"]["le"] == "+Inf") inf = last;
    } else if (s["name"] == family + "_count") {
      count = s["value"].get<double>();
    }
  }
  EXPECT_EQ(inf, count);
}

// A regress job long enough to be running whenever the test looks (it is cancelled).
constexpr char kLongJob[] =
    "version: 1\nname: watch-me\nseed: 3\npipeline:\n"
    "  - stage: regress\n    world_size: {min: 1, max: 1}\n"
    "    options: {steps: 2000000, hidden: 16, global_batch: 16}\n";

class CoordinatorHttp : public ::testing::Test {
 protected:
  void SetUp() override {
    ProcessCluster::Options o = ProcessCluster::WithWorkers(1);
    o.coordinator_args = {"--http", "127.0.0.1:0"};
    cluster_ = std::make_unique<ProcessCluster>(o);
    ASSERT_TRUE(cluster_->Start().ok()) << cluster_->Logs();
    base_ = cluster_->CoordinatorHttpUrl();
    ASSERT_FALSE(base_.empty()) << cluster_->coordinator()->Output();
    const std::string spec = cluster_->dir() + "/long.yaml";
    std::ofstream(spec) << kLongJob;
    RunResult r = cluster_->Cli({"submit", spec});
    ASSERT_EQ(r.exit_code, 0) << r.output;
    // Running, with a few rows of metric history on the coordinator.
    ASSERT_TRUE(WaitFor(
        [&] {
          auto [code, body] = Get(base_, "/api/jobs/job-1/metrics");
          if (code != 200) return false;
          const json j = json::parse(body, nullptr, false);
          return !j.is_discarded() && j["stages"].size() == 1 && j["stages"][0]["rows"].size() >= 5;
        },
        60000))
        << cluster_->Logs();
  }
  void TearDown() override {
    if (cluster_) cluster_->Cli({"cancel", "job-1"});
  }
  std::unique_ptr<ProcessCluster> cluster_;
  std::string base_;
};

TEST_F(CoordinatorHttp, MetricsAndTheJsonApiDescribeTheRunningJob) {
  TempDir dir("observe-coord");
  auto [code, page] = Get(base_, "/metrics");
  ASSERT_EQ(code, 200);
  const json m = ParsePrometheus(page, dir);
  EXPECT_EQ(SampleValue(m, "wla3_jobs", "wla3_jobs", {{"state", "running"}}), 1) << page;
  EXPECT_EQ(SampleValue(m, "wla3_jobs", "wla3_jobs", {{"state", "failed"}}), 0) << page;
  EXPECT_EQ(SampleValue(m, "wla3_workers", "wla3_workers", {{"state", "busy"}}), 1) << page;
  const json stage = {{"job", "job-1"}, {"job_name", "watch-me"}, {"stage", "regress"}};
  EXPECT_EQ(SampleValue(m, "wla3_stage_world_size", "wla3_stage_world_size", stage), 1) << page;
  EXPECT_EQ(SampleValue(m, "wla3_stage_total", "wla3_stage_total", stage), 2000000) << page;
  EXPECT_GT(SampleValue(m, "wla3_stage_progress", "wla3_stage_progress", stage), 0) << page;
  json loss = stage;
  loss["branch"] = "smooth";
  EXPECT_GT(SampleValue(m, "wla3_stage_loss", "wla3_stage_loss", loss), 0) << page;
  json compute = stage;
  compute["part"] = "compute";
  EXPECT_GE(SampleValue(m, "wla3_stage_step_ms", "wla3_stage_step_ms", compute), 0) << page;
  // The CLI's submit and this test's API reads were counted.
  EXPECT_EQ(m["wla3_control_requests"]["type"], "counter");
  EXPECT_GE(SampleValue(m, "wla3_control_requests", "wla3_control_requests_total",
                        {{"op", "submit"}, {"code", "ok"}}),
            1)
      << page;
  EXPECT_GE(SampleValue(m, "wla3_control_requests", "wla3_control_requests_total",
                        {{"op", "metrics"}, {"code", "ok"}}),
            1)
      << page;

  // The JSON API answers as the CLI does, and says what was wrong with a bad request.
  auto [jobs_code, jobs] = Get(base_, "/api/jobs?active=1");
  ASSERT_EQ(jobs_code, 200);
  EXPECT_EQ(json::parse(jobs)["jobs"][0]["id"], "job-1");
  auto [status_code, status] = Get(base_, "/api/jobs/job-1");
  ASSERT_EQ(status_code, 200);
  EXPECT_EQ(json::parse(status)["stages"][0]["state"], "running");
  auto [workers_code, workers] = Get(base_, "/api/workers");
  ASSERT_EQ(workers_code, 200);
  EXPECT_EQ(json::parse(workers)["workers"][0]["state"], "busy");
  auto [missing_code, missing] = Get(base_, "/api/jobs/job-9");
  EXPECT_EQ(missing_code, 404);
  EXPECT_EQ(json::parse(missing)["error"], "not_found");
  auto [bad_code, bad] = Get(base_, "/api/jobs/job-1/metrics?stage=x");
  EXPECT_EQ(bad_code, 400);
  EXPECT_NE(json::parse(bad)["message"].get<std::string>().find("stage=x"), std::string::npos);
  // Read-only: nothing over HTTP changes a job.
  httplib::Client client(base_);
  auto post = client.Post("/api/jobs", "version: 1", "text/yaml");
  ASSERT_TRUE(post);
  EXPECT_EQ(post->status, 405);
  auto [after_code, after] = Get(base_, "/api/jobs");
  EXPECT_EQ(json::parse(after)["jobs"].size(), 1u);
}

TEST_F(CoordinatorHttp, DashboardInChromiumShowsTheJobItsStageAndALiveLossCurve) {
  TempDir dir("observe-dash");
  // The default virtual time is enough for the page's first fetches and one refresh.
  auto dumped = DumpDom(base_ + "/", dir.File("profile"));
  ASSERT_TRUE(dumped.ok()) << dumped.status().ToString();
  const std::string& dom = *dumped;
  // The page chose the running job, listed it, and drew its stage's loss curve.
  EXPECT_NE(dom.find("data-job=\"job-1\""), std::string::npos) << dom;
  EXPECT_NE(dom.find("<td>watch-me</td>"), std::string::npos) << dom;
  EXPECT_NE(dom.find("<tr data-stage=\"regress\">"), std::string::npos) << dom;
  EXPECT_NE(dom.find("<svg class=\"chart\""), std::string::npos) << dom;
  EXPECT_NE(dom.find("data-stage=\"regress\" role=\"img\""), std::string::npos) << dom;
  const size_t curve = dom.find("class=\"curve\"");
  ASSERT_NE(curve, std::string::npos) << dom;
  // A drawn curve has points: at least five "x,y" pairs from the metric history.
  const size_t points = dom.find("points=\"", curve);
  ASSERT_NE(points, std::string::npos);
  const std::string pts = dom.substr(points + 8, dom.find('"', points + 8) - points - 8);
  EXPECT_GE(std::count(pts.begin(), pts.end(), ','), 5) << pts;
  EXPECT_NE(dom.find("data-metric=\"loss_smooth\""), std::string::npos);
  // The status line says the last refresh succeeded (an error there names the failure).
  EXPECT_NE(dom.find("<span id=\"refresh\" class=\"\">updated "), std::string::npos) << dom;

  // And a screenshot of it (docs/images/dashboard.png is one of these).
  const std::string kept = BinDir() + "/../test-artifacts";
  std::filesystem::create_directories(kept);
  const std::string png = kept + "/dashboard.png";
  std::vector<std::string> args = HeadlessChromiumFlags(dir.File("profile"));
  args.push_back("--screenshot=" + png);
  args.push_back(base_ + "/");
  auto r = RunProcess(Command(FindOnPath("chromium"), args), Deadline::InMillis(90000));
  ASSERT_TRUE(r.ok() && r->exit_code == 0) << (r.ok() ? r->output : r.status().ToString());
  std::ifstream in(png, std::ios::binary);
  std::string head(8, '\0');
  in.read(head.data(), 8);
  EXPECT_EQ(head, "\x89PNG\r\n\x1a\n") << png;
}

// An eval job's rollout videos, as a user sees them: written by the eval stage on a
// worker, listed and served by the coordinator, played by the dashboard in Chromium.
TEST(DashboardVideos, TheEvalStagesRolloutVideosPlayInTheDashboard) {
  ProcessCluster::Options o = ProcessCluster::WithWorkers(1);
  o.coordinator_args = {"--http", "127.0.0.1:0"};
  ProcessCluster cluster(o);
  ASSERT_TRUE(cluster.Start().ok()) << cluster.Logs();
  const std::string base = cluster.CoordinatorHttpUrl();
  const std::string spec = cluster.dir() + "/eval.yaml";
  std::ofstream(spec) << "version: 1\nname: videos\npipeline:\n  - stage: eval\n"
                         "    options: {policy: zero, tasks: \"eraser,book\", settings: standard, "
                         "episodes: 1, max_steps: 15, lockstep: true}\n";
  RunResult r = cluster.Cli({"submit", spec, "--wait"});
  ASSERT_EQ(r.exit_code, 0) << r.output << cluster.Logs();
  // And a doctor job, whose figures the workers table shows.
  r = cluster.Cli({"submit", RepoDir() + "/deploy/jobs/doctor.yaml", "--wait"});
  ASSERT_EQ(r.exit_code, 0) << r.output << cluster.Logs();
  auto [code, body] = Get(base, "/api/jobs/job-1/files?under=0-eval/videos");
  ASSERT_EQ(code, 200) << body;
  const json files = json::parse(body)["files"];
  ASSERT_EQ(files.size(), 2u) << body;
  EXPECT_EQ(files[0]["path"], "0-eval/videos/book_standard_1000.mp4");

  TempDir dir("observe-videos");
  BrowserOptions browser;
  browser.virtual_time_ms = 8000;
  auto dom = DumpDom(base + "/#job-1", dir.File("profile"), browser);
  ASSERT_TRUE(dom.ok()) << dom.status().ToString();
  // The worker's row carries its doctor figures from job-2.
  EXPECT_NE(dom->find("data-doctor=\"job-2\""), std::string::npos) << *dom;
  for (const char* video :
       {"0-eval/videos/book_standard_1000.mp4", "0-eval/videos/eraser_standard_1000.mp4"}) {
    const size_t at = dom->find("data-video=\"" + std::string(video) + "\"");
    ASSERT_NE(at, std::string::npos) << video << "\n" << *dom;
    const std::string figure = dom->substr(at, dom->find("</figure>", at) - at);
    EXPECT_EQ(figure.find("data-error"), std::string::npos) << figure;
    const size_t d = figure.find("data-duration=\"");
    ASSERT_NE(d, std::string::npos) << "the browser decoded no frame: " << figure;
    // 15 control steps and a second on the outcome, at 30 frames per second.
    EXPECT_NEAR(std::stod(figure.substr(d + 15)), (1 + 15 + 30) / 30.0, 0.1) << figure;
  }
  // The same file through `wla3 artifacts`, over DDS.
  r = cluster.Cli({"artifacts", "job-1", "0-eval/videos/book_standard_1000.mp4", "--get", "--out",
                   dir.File("got")});
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(std::filesystem::file_size(dir.File("got/0-eval/videos/book_standard_1000.mp4")),
            files[0]["size"].get<uintmax_t>());
}

TEST(PolicyHttp, MetricsCountObservationsChunksRefusalsAndLatency) {
  TempDir dir("observe-policy");
  const int domain = UniqueDomain();
  auto p = Command(BinPath("wla3-policy"), {"--policy", "zero", "--domain", std::to_string(domain),
                                            "--metrics", "127.0.0.1:0"});
  p.output_path = dir.File("policy.log");
  auto policy = ChildProcess::Spawn(p);
  ASSERT_TRUE(policy.ok()) << policy.status().ToString();
  ASSERT_TRUE((*policy)->WaitForOutput("wla3-policy ready", Deadline::InMillis(20000)))
      << (*policy)->Output();
  const std::string out = (*policy)->Output();
  const size_t at = out.find("metrics http://");
  ASSERT_NE(at, std::string::npos) << out;
  const size_t begin = at + 8, end = out.find("/metrics", begin);
  const std::string base = out.substr(begin, end - begin);

  auto participant = dds::Participant::Create(policy::test::ProbeOptions(domain));
  ASSERT_TRUE(participant.ok()) << participant.status().ToString();
  policy::test::Collector seen;
  ASSERT_TRUE(seen.Open(**participant).ok());
  auto writer = dds::Writer<policy::test::msg::ObservationPubSubType>::Create(
      **participant, "rt/wla3/observations", {.reliable = true, .history_depth = 8});
  ASSERT_TRUE(writer.ok()) << writer.status().ToString();
  // Good observations until chunks come back, then three of another embodiment.
  uint64_t seq = 0;
  ASSERT_TRUE(WaitFor(
      [&] {
        auto o = policy::test::MakeObservation("bench-1", ++seq);
        (void)(*writer)->Write(o);
        return seen.Locked([&] { return seen.chunk_robots.size() >= 5; });
      },
      20000))
      << (*policy)->Output();
  for (int i = 0; i < 3; ++i) {
    auto o = policy::test::MakeObservation("bench-2", 1000 + i);
    o.embodiment("franka");
    (void)(*writer)->Write(o);
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  json m;
  ASSERT_TRUE(WaitFor(
      [&] {
        auto [code, page] = Get(base, "/metrics");
        if (code != 200) return false;
        m = ParsePrometheus(page, dir);
        return SampleValue(m, "wla3_policy_observations_refused",
                           "wla3_policy_observations_refused_total",
                           {{"reason", "unknown_embodiment"}}) == 3;
      },
      10000))
      << m.dump(1);
  EXPECT_EQ(SampleValue(m, "wla3_policy_info", "wla3_policy_info", {{"policy", "zero-compute"}}),
            1);
  const double published = SampleValue(m, "wla3_policy_chunks_published",
                                       "wla3_policy_chunks_published_total", json::object());
  EXPECT_GE(published, 5);
  EXPECT_GE(
      SampleValue(m, "wla3_policy_observations", "wla3_policy_observations_total", json::object()),
      published + 3);
  // One latency per published chunk, every one of them well under the top bucket.
  ExpectHistogramConsistent(m, "wla3_policy_chunk_latency_ms");
  EXPECT_EQ(SampleValue(m, "wla3_policy_chunk_latency_ms", "wla3_policy_chunk_latency_ms_count",
                        json::object()),
            published);
  EXPECT_EQ(SampleValue(m, "wla3_policy_chunk_latency_ms", "wla3_policy_chunk_latency_ms_bucket",
                        {{"le", "5000"}}),
            published);
  EXPECT_EQ(SampleValue(m, "wla3_policy_robots", "wla3_policy_robots", {{"state", "error"}}), 1);
  (*policy)->Terminate();
  EXPECT_TRUE((*policy)->Wait(Deadline::InMillis(10000)).has_value());
}

}  // namespace
}  // namespace wla3::testing
