// The control plane across real processes over DDS: wla3-coordinator, wla3-worker and
// the wla3 CLI on a private domain (DESIGN.md §2: the DDS transport is tested here).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <thread>

#include "wla3/jobs/dds_transport.h"
#include "wla3/testing/process_cluster.h"

namespace wla3 {
namespace {

using nlohmann::json;
using testing::ProcessCluster;
using testing::RepoDir;

json J(const std::string& text) {
  json j = json::parse(text, nullptr, false);
  return j.is_discarded() ? json::object() : j;
}

std::string WriteFile(const std::string& dir, const std::string& name, const std::string& text) {
  std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

TEST(SpineCli, FailsFastAndClearlyWithoutACoordinator) {
  ProcessCluster c(0);  // nothing started: no coordinator on its domain
  auto r = c.Cli({"--timeout-ms", "3000", "workers"});
  EXPECT_EQ(r.exit_code, 3) << r.output;
  EXPECT_LT(r.seconds, 8.0);
  EXPECT_NE(r.output.find("no coordinator reachable (DDS domain " + std::to_string(c.domain())),
            std::string::npos)
      << r.output;
  r = c.Cli({"--timeout-ms", "3000", "submit", RepoDir() + "/deploy/jobs/doctor.yaml"});
  EXPECT_EQ(r.exit_code, 3) << r.output;
}

TEST(SpineCli, DoctorJobRunsOnBothWorkersAndReportsATable) {
  ProcessCluster c(2);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  // Slowed down (12 rounds, 250 ms apart) so the watcher sees it running.
  std::string spec = WriteFile(c.dir(), "doctor.yaml",
                               "version: 1\nname: doctor\npipeline:\n  - stage: doctor\n"
                               "    world_size: {min: 2, max: 2}\n    options:\n"
                               "      rounds: 12\n      round_interval_ms: 250\n");
  auto sub = c.Cli({"submit", spec});
  ASSERT_EQ(sub.exit_code, 0) << sub.output << c.Logs();
  std::string id = sub.output.substr(0, sub.output.find('\n'));
  EXPECT_EQ(id, "job-1");
  auto watch = c.Cli({"watch", "--no-tty", id}, 120000);
  ASSERT_EQ(watch.exit_code, 0) << watch.output << c.Logs();
  EXPECT_NE(watch.output.find("job-1 doctor [running] stage 1/1 doctor ["), std::string::npos)
      << watch.output;
  EXPECT_NE(watch.output.find("job-1 succeeded"), std::string::npos) << watch.output;
  EXPECT_NE(watch.output.find("RANK  WORKER  HOST"), std::string::npos) << watch.output;
  EXPECT_NE(watch.output.find("GFLOPS  RTT_US_P50  RTT_US_P99  BANDWIDTH_MBPS"), std::string::npos);

  int rc = 0;
  json st = J(c.CliJson({"status", id}, &rc));
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(st["state"], "succeeded");
  ASSERT_EQ(st["attempts"].size(), 1u);
  const json& ranks = st["result"]["stages"][0]["result"]["ranks"];
  ASSERT_EQ(ranks.size(), 2u);
  for (const auto& row : ranks) {
    EXPECT_GT(row["gflops"].get<double>(), 0) << row.dump();
    EXPECT_GT(row["rtt_us_p50"].get<double>(), 0) << row.dump();
    EXPECT_GT(row["bandwidth_MBps"].get<double>(), 0) << row.dump();
    EXPECT_EQ(row["rounds"], 12);
  }
  auto logs = c.Cli({"logs", id});
  EXPECT_EQ(logs.exit_code, 0);
  EXPECT_NE(logs.output.find("attempt_started"), std::string::npos) << logs.output;
  EXPECT_NE(logs.output.find("job_succeeded"), std::string::npos) << logs.output;
  // The coordinator kept rank 0's reported metrics over the 12 rounds (3 s): several rows,
  // in round order, the final round among them.
  json history = J(c.CliJson({"metrics", id}, &rc));
  ASSERT_EQ(rc, 0);
  const json& rows = history["stages"][0]["rows"];
  ASSERT_GE(rows.size(), 3u) << history.dump();
  EXPECT_EQ(rows.back()["step"], 12) << history.dump();
  for (size_t i = 1; i < rows.size(); ++i) EXPECT_GT(rows[i]["step"], rows[i - 1]["step"]);
  EXPECT_GT(rows.back()["metrics"]["gflops"].get<double>(), 0) << history.dump();
  auto csv = c.Cli({"metrics", id, "--stage", "doctor", "--csv"});
  EXPECT_EQ(csv.exit_code, 0) << csv.output;
  EXPECT_EQ(csv.output.substr(0, csv.output.find('\n')),
            "stage,step,time_ms,bandwidth_MBps,gflops,rtt_us_p50")
      << csv.output;
  // A watcher that comes after the end sees the final state at once.
  auto late = c.Cli({"watch", "--no-tty", id}, 20000);
  EXPECT_EQ(late.exit_code, 0) << late.output;
  EXPECT_LT(late.seconds, 10.0);
  json list = J(c.CliJson({"status"}, &rc));
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(list["jobs"].size(), 1u);
  json workers = J(c.CliJson({"workers"}, &rc));
  EXPECT_EQ(rc, 0);
  EXPECT_EQ(workers["workers"].size(), 2u);
}

// The paths an example names in "# requires: PATH" lines (inputs another step makes,
// such as recorded episodes) that do not exist here.
std::vector<std::string> MissingRequirements(const std::string& spec_path) {
  std::ifstream in(spec_path);
  std::vector<std::string> missing;
  const std::string kTag = "# requires: ";
  for (std::string line; std::getline(in, line);) {
    if (line.rfind(kTag, 0) != 0) continue;
    std::string path = line.substr(kTag.size());
    if (!std::filesystem::exists(path)) missing.push_back(path);
  }
  return missing;
}

// True when the example says "# long: ..." (it runs end to end elsewhere, on small
// counts, e.g. tests/integration/pipeline for quickstart.yaml).
bool IsLong(const std::string& spec_path) {
  std::ifstream in(spec_path);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("# long: ", 0) == 0) return true;
  return false;
}

// Every example under deploy/jobs/ is accepted by the coordinator, and completes on a
// local cluster once what it declares with "# requires:" exists (the owner's test makes
// it and runs it then). A long example is submitted and cancelled: its spec must pass
// every submit-time check.
TEST(SpineCli, EveryExampleSpecSucceeds) {
  ProcessCluster c(2);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(RepoDir() + "/deploy/jobs")) {
    if (e.path().extension() != ".yaml") continue;
    auto missing = MissingRequirements(e.path().string());
    if (!missing.empty()) {
      std::cout << "not run here: " << e.path().filename().string() << " requires "
                << missing.front() << "\n";
      continue;
    }
    auto sub = c.Cli({"submit", e.path().string()});
    ASSERT_EQ(sub.exit_code, 0) << e.path() << ": " << sub.output;
    std::string id = sub.output.substr(0, sub.output.find('\n'));
    if (IsLong(e.path().string())) {
      auto cancel = c.Cli({"cancel", id});
      EXPECT_EQ(cancel.exit_code, 0) << e.path() << ": " << cancel.output;
      auto watch = c.Cli({"watch", "--no-tty", id}, 60000);
      EXPECT_EQ(watch.exit_code, 2) << e.path() << " (cancelled):\n" << watch.output;
      continue;
    }
    ++n;
    auto watch = c.Cli({"watch", "--no-tty", id}, 300000);
    EXPECT_EQ(watch.exit_code, 0) << e.path() << ":\n" << watch.output << c.Logs();
  }
  EXPECT_GE(n, 1);
}

TEST(SpineCli, CancelStopsARunningJobAndFreesItsWorkers) {
  ProcessCluster c(2);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  std::string spec = WriteFile(c.dir(), "long.yaml",
                               "version: 1\nname: long\npipeline:\n  - stage: doctor\n"
                               "    world_size: 2\n    options:\n      rounds: 1000\n"
                               "      gemm_n: 32\n      ping_count: 2\n"
                               "      payload_bytes: 1024\n      round_interval_ms: 50\n");
  auto sub = c.Cli({"submit", spec});
  ASSERT_EQ(sub.exit_code, 0) << sub.output;
  ASSERT_TRUE(c.WaitForWorkers(2, "busy", Deadline::InMillis(20000))) << c.Logs();
  auto cancel = c.Cli({"cancel", "job-1"});
  EXPECT_EQ(cancel.exit_code, 0) << cancel.output;
  auto watch = c.Cli({"watch", "--no-tty", "job-1"}, 20000);
  EXPECT_EQ(watch.exit_code, 2) << watch.output;
  EXPECT_TRUE(c.WaitForWorkers(2, "idle", Deadline::InMillis(10000))) << c.Logs();
  auto again = c.Cli({"cancel", "job-1"});
  EXPECT_EQ(again.exit_code, 4);
  EXPECT_NE(again.output.find("already been cancelled"), std::string::npos) << again.output;
}

TEST(SpineCli, BadSpecIsRefusedWithItsLocationAndNothingIsScheduled) {
  ProcessCluster c(1);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  std::string spec = WriteFile(c.dir(), "bad.yaml",
                               "version: 1\nname: bad\npipeline:\n  - stage: doctor\n"
                               "    options:\n      rounds: 0\n");
  auto r = c.Cli({"submit", spec});
  EXPECT_EQ(r.exit_code, 4);
  EXPECT_NE(r.output.find(spec + ":6:15: pipeline[0].options.rounds: 0 is out of range (rule: "
                                 "1 <= rounds <= 100000"),
            std::string::npos)
      << r.output;
  int rc = 0;
  EXPECT_EQ(J(c.CliJson({"status"}, &rc))["jobs"].size(), 0u);
  EXPECT_EQ(c.Cli({"status", "job-42"}).exit_code, 4);
  EXPECT_EQ(c.Cli({"watch", "job-42"}).exit_code, 4);
}

// Requests the CLI would never send, straight onto the request topic.
TEST(SpineCoordinator, GarbageRequestsGetErrorRepliesAndItStaysUp) {
  ProcessCluster c(0);
  ASSERT_TRUE(c.StartCoordinator().ok()) << c.Logs();
  jobs::DdsTransportOptions o;
  o.participant.domain = c.domain();
  o.participant.profile = "local";
  o.liveliness_lease_ms = 2000;
  auto t = jobs::MakeDdsClientTransport(o);
  ASSERT_TRUE(t.ok()) << t.status().ToString();
  auto call = [&](jobs::ControlRequestMsg r) {
    auto rep = (*t)->Call(r, Deadline::InMillis(10000));
    EXPECT_TRUE(rep.ok()) << rep.status().ToString();
    return rep.ok() ? *rep : jobs::ControlReplyMsg{};
  };
  jobs::ControlRequestMsg r;
  r.op = "drop_tables";
  EXPECT_EQ(call(r).code, "invalid_argument");
  r.op = "";
  EXPECT_EQ(call(r).code, "invalid_argument");
  r.op = "status";
  r.job_id = std::string(300000, 'j');  // a huge id
  EXPECT_EQ(call(r).code, "invalid_argument");
  r.job_id = "job-404";
  EXPECT_EQ(call(r).code, "not_found");
  r.op = "cancel";
  EXPECT_EQ(call(r).code, "not_found");
  r.op = "logs";
  r.job_id = "'; DROP TABLE jobs; --";
  EXPECT_EQ(call(r).code, "not_found");
  r.op = "submit";
  r.job_id.clear();
  r.spec_text = std::string(3 << 20, 'x');  // larger than any spec
  EXPECT_EQ(call(r).code, "invalid_argument");
  r.spec_text = "version: 1\nname: x\npipeline:\n  - stage: doctor\n    options: {gemm_n: -5}\n";
  r.spec_name = "garbage.yaml";
  auto rep = call(r);
  EXPECT_EQ(rep.code, "out_of_range");
  EXPECT_NE(rep.message.find("garbage.yaml:5:23"), std::string::npos) << rep.message;
  r.spec_text = std::string("\0\x01\x02\xff", 4);
  EXPECT_EQ(call(r).code, "invalid_argument");
  r.op = "list";
  r.args_json = "{\"limit\": \"lots\"}";
  EXPECT_EQ(call(r).code, "ok");
  r.version = 7;
  EXPECT_EQ(call(r).code, "failed_precondition");
  // Still up, nothing accepted.
  auto list = c.Cli({"--json", "status"});
  EXPECT_EQ(list.exit_code, 0) << list.output << c.Logs();
  EXPECT_EQ(J(list.output)["jobs"].size(), 0u);
  EXPECT_TRUE(c.coordinator()->Running());
}

}  // namespace
}  // namespace wla3
