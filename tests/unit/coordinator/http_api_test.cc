#include "wla3/coordinator/http_api.h"

#include <gtest/gtest.h>
#include <httplib.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <nlohmann/json.hpp>
#include <thread>

#include "wla3/testing/gate_stage.h"
#include "wla3/testing/in_process_cluster.h"
#include "wla3/testing/support.h"

namespace wla3::coordinator {
namespace {

using nlohmann::json;

class HttpApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    gate_ = std::make_shared<testing::GateState>();
    testing::RegisterGateStage(registry_, "doctor", gate_);
    testing::InProcessCluster::Options o;
    o.db_path = dir_.File("jobs.db");
    o.artifact_dir = dir_.File("art");
    o.registry = &registry_;
    cluster_ = std::make_unique<testing::InProcessCluster>(o);
    ASSERT_TRUE(cluster_->StartCoordinator().ok());
    ASSERT_TRUE(cluster_->AddWorker("w1").ok());
    ASSERT_TRUE(cluster_->WaitForIdleWorkers(1, Deadline::InMillis(5000)));
    AddHttpRoutes(server_, *cluster_->scheduler());
    ASSERT_TRUE(server_.Start(http::Address{"127.0.0.1", 0}).ok());
  }
  void TearDown() override {
    gate_->Release();
    server_.Stop();
  }
  std::pair<int, json> GetJson(const std::string& path) {
    httplib::Client c("127.0.0.1", server_.port());
    c.set_read_timeout(5);
    auto r = c.Get(path.c_str());
    if (!r) return {-1, json()};
    EXPECT_EQ(r->get_header_value("Content-Type"), "application/json") << path;
    return {r->status, json::parse(r->body, nullptr, false)};
  }
  testing::TempDir dir_;
  std::shared_ptr<testing::GateState> gate_;
  stages::StageRegistry registry_;
  std::unique_ptr<testing::InProcessCluster> cluster_;
  http::Server server_;
};

TEST_F(HttpApiTest, ServesWhatTheCliSeesAndNamesWhatIsWrongWithARequest) {
  auto job = cluster_->Submit("version: 1\nname: gate\npipeline:\n  - stage: doctor\n");
  ASSERT_TRUE(job.ok()) << job.status().ToString();
  ASSERT_TRUE(testing::WaitFor([&] { return gate_->started.load() >= 1; }, 5000));

  auto [code, jobs] = GetJson("/api/jobs?limit=5&active=1");
  ASSERT_EQ(code, 200);
  ASSERT_EQ(jobs["jobs"].size(), 1u);
  EXPECT_EQ(jobs["jobs"][0]["id"], *job);
  EXPECT_EQ(jobs["jobs"][0]["current_stage"], "doctor");
  auto [status_code, status] = GetJson("/api/jobs/" + *job);
  ASSERT_EQ(status_code, 200);
  // Exactly the body of the CLI's status request.
  auto cli = cluster_->Call("status", *job);
  ASSERT_TRUE(cli.ok());
  EXPECT_EQ(status["stages"], json::parse(cli->body_json)["stages"]);
  auto [metrics_code, metrics] = GetJson("/api/jobs/" + *job + "/metrics?stage=0&limit=10");
  ASSERT_EQ(metrics_code, 200);
  EXPECT_EQ(metrics["stages"][0]["name"], "doctor");
  auto [logs_code, logs] = GetJson("/api/jobs/" + *job + "/logs?after=0");
  ASSERT_EQ(logs_code, 200);
  EXPECT_EQ(logs["events"][0]["kind"], "submitted");
  auto [workers_code, workers] = GetJson("/api/workers");
  ASSERT_EQ(workers_code, 200);
  EXPECT_EQ(workers["workers"][0]["id"], "w1");

  auto [missing_code, missing] = GetJson("/api/jobs/job-404");
  EXPECT_EQ(missing_code, 404);
  EXPECT_EQ(missing["error"], "not_found");
  auto [stage_code, stage] = GetJson("/api/jobs/" + *job + "/metrics?stage=7");
  EXPECT_EQ(stage_code, 404);
  EXPECT_NE(stage["message"].get<std::string>().find("no stage 7"), std::string::npos);
  for (const char* bad : {"/api/jobs?limit=-1", "/api/jobs?active=yes",
                          "/api/jobs/job-1/metrics?limit=1", "/api/jobs/job-1/logs?after=x"}) {
    auto [bad_code, body] = GetJson(bad);
    EXPECT_EQ(bad_code, 400) << bad;
    EXPECT_EQ(body["error"], "invalid_argument") << bad;
  }
}

TEST_F(HttpApiTest, ServesAJobsFilesTypedForTheBrowserAndNothingOutsideItsFolder) {
  auto job = cluster_->Submit("version: 1\nname: gate\npipeline:\n  - stage: doctor\n");
  ASSERT_TRUE(job.ok());
  const std::string stage = dir_.File("art/" + *job + "/0-doctor");
  std::filesystem::create_directories(stage + "/videos");
  std::string video(5000, '\0');
  for (size_t i = 0; i < video.size(); ++i) video[i] = static_cast<char>(i % 251);
  std::ofstream(stage + "/videos/book_standard_1000.mp4", std::ios::binary) << video;
  std::ofstream(dir_.File("art/outside.txt")) << "not the job's";

  auto [code, listing] = GetJson("/api/jobs/" + *job + "/files?under=0-doctor/videos");
  ASSERT_EQ(code, 200);
  ASSERT_EQ(listing["files"].size(), 1u);
  EXPECT_EQ(listing["files"][0]["path"], "0-doctor/videos/book_standard_1000.mp4");
  EXPECT_EQ(listing["files"][0]["size"], 5000);
  httplib::Client c("127.0.0.1", server_.port());
  auto r = c.Get(("/api/jobs/" + *job + "/files/0-doctor/videos/book_standard_1000.mp4").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "video/mp4");
  EXPECT_TRUE(r->body == video);
  // A browser seeking in a video asks for a byte range.
  auto part = c.Get(("/api/jobs/" + *job + "/files/0-doctor/videos/book_standard_1000.mp4").c_str(),
                    {{"Range", "bytes=100-199"}});
  ASSERT_TRUE(part);
  EXPECT_EQ(part->status, 206);
  EXPECT_TRUE(part->body == video.substr(100, 100));
  for (const std::string bad :
       {"/files/../outside.txt", "/files/0-doctor/%2E%2E/%2E%2E/outside.txt",
        "/files/0-doctor/videos/nothing.mp4", "/files?under=../.."}) {
    auto [bad_code, body] = GetJson("/api/jobs/" + *job + bad);
    EXPECT_TRUE(bad_code == 400 || bad_code == 404) << bad << " " << bad_code;
    EXPECT_TRUE(body.contains("message")) << bad;
  }
  auto [none_code, none] = GetJson("/api/jobs/job-404/files");
  EXPECT_EQ(none_code, 404);
}

TEST_F(HttpApiTest, MetricsCountJobsWorkersAndRequests) {
  auto job = cluster_->Submit("version: 1\nname: gate\npipeline:\n  - stage: doctor\n");
  ASSERT_TRUE(job.ok());
  ASSERT_TRUE(testing::WaitFor([&] { return gate_->started.load() >= 1; }, 5000));
  httplib::Client c("127.0.0.1", server_.port());
  ASSERT_TRUE(c.Get("/api/jobs/job-404"));
  auto r = c.Get("/metrics");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->get_header_value("Content-Type"), "text/plain; version=0.0.4; charset=utf-8");
  const std::string& page = r->body;
  EXPECT_NE(page.find("wla3_jobs{state=\"running\"} 1\n"), std::string::npos) << page;
  EXPECT_NE(page.find("wla3_jobs{state=\"queued\"} 0\n"), std::string::npos) << page;
  EXPECT_NE(page.find("wla3_workers{state=\"busy\"} 1\n"), std::string::npos) << page;
  EXPECT_NE(page.find("wla3_stage_world_size{job=\"" + *job +
                      "\",job_name=\"gate\",stage=\"doctor\",stage_index=\"0\"} 1\n"),
            std::string::npos)
      << page;
  EXPECT_NE(page.find("wla3_control_requests_total{op=\"submit\",code=\"ok\"} 1\n"),
            std::string::npos)
      << page;
  EXPECT_NE(page.find("wla3_control_requests_total{op=\"status\",code=\"not_found\"} 1\n"),
            std::string::npos)
      << page;
}

TEST(RenderPrometheus, WritesTheLiveStepTimesAndLossesOfEveryRunningStage) {
  SchedulerMetrics m;
  m.jobs_by_state = {{"running", 1}};
  m.workers_by_state = {{"busy", 2}};
  SchedulerMetrics::Stage s;
  s.job_id = "job-3";
  s.job_name = "mid";
  s.stage_name = "gpm_mid";
  s.stage_index = 4;
  s.world = 2;
  s.step = 120;
  s.total = 6000;
  s.unit = "step";
  s.rate = 14.5;
  s.metrics_json = R"({"loss_rob": 0.25, "loss_obj": null, "compute_ms": 44, "comm_ms": 3.5,
                       "lr": 0.001})";
  m.running.push_back(s);
  s.job_id = "job-4";
  s.metrics_json = "not json";  // a stage whose report is unreadable still has its progress
  m.running.push_back(s);
  m.requests[{"list", "ok"}] = 7;
  const std::string page = RenderPrometheus(m);
  const std::string l = "job=\"job-3\",job_name=\"mid\",stage=\"gpm_mid\",stage_index=\"4\"";
  for (const std::string& line :
       {"wla3_stage_progress{" + l + ",unit=\"step\"} 120\n",
        "wla3_stage_total{" + l + ",unit=\"step\"} 6000\n",
        "wla3_stage_rate_per_second{" + l + ",unit=\"step\"} 14.5\n",
        "wla3_stage_step_ms{" + l + ",part=\"compute\"} 44\n",
        "wla3_stage_step_ms{" + l + ",part=\"comm\"} 3.5\n",
        "wla3_stage_loss{" + l + ",branch=\"rob\"} 0.25\n",
        std::string("wla3_stage_progress{job=\"job-4\","),
        std::string("wla3_control_requests_total{op=\"list\",code=\"ok\"} 7\n")})
    EXPECT_NE(page.find(line), std::string::npos) << line << "\n" << page;
  // A loss that was never set is left out, not written as 0; lr is not a loss.
  EXPECT_EQ(page.find("branch=\"obj\""), std::string::npos) << page;
  EXPECT_EQ(page.find("job-4\",job_name=\"mid\",stage=\"gpm_mid\",stage_index=\"4\",part"),
            std::string::npos);
}

TEST(DashboardPage, IsOneSelfContainedPageThatSetsUserTextAsText) {
  const std::string& page = DashboardPage();
  EXPECT_EQ(page.rfind("<!doctype html>", 0), 0u);
  // No external assets: nothing fetched from another origin.
  for (const char* external : {"src=\"http", "href=\"http", "@import", "src=\"//", "href=\"//"})
    EXPECT_EQ(page.find(external), std::string::npos) << external;
  // Job names and messages are user input: never parsed as markup.
  EXPECT_EQ(page.find("innerHTML"), std::string::npos);
  EXPECT_EQ(page.find("insertAdjacentHTML"), std::string::npos);
  EXPECT_EQ(page.find("document.write"), std::string::npos);
  for (const char* route : {"/api/jobs", "/api/workers", "/metrics?limit", "/logs"})
    EXPECT_NE(page.find(route), std::string::npos) << route;
}

}  // namespace
}  // namespace wla3::coordinator
