// A cluster on the secure profile (docs/security.md): real coordinator, worker and CLI
// processes with identities from deploy/security/make-pki, and probes in this process
// that try what an outsider, or an insider outside its role, would. Then confined job
// specs (core/jobs/path_rules.h) against a real coordinator and worker.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "wla3/dds/endpoint.h"
#include "wla3/dds/participant.h"
#include "wla3/dds/security.h"
#include "wla3/idl/control_topics.h"
#include "wla3/idl/robot_topics.h"
#include "wla3/testing/process_cluster.h"
#include "wla3/testing/support.h"
#include "wla3_idl/controlPubSubTypes.h"
#include "wla3_idl/robotPubSubTypes.h"

namespace wla3 {
namespace {

using testing::ProcessCluster;
namespace ctl = ::wla3::control;

dds::TopicQos LatestPerKey() {
  return dds::TopicQos{.reliable = true, .transient_local = true, .history_depth = 1};
}

// make-pki into `dir`; "" when it worked, else its output.
std::string MakePki(const std::string& dir) {
  auto p = testing::Command(testing::RepoDir() + "/deploy/security/make-pki", {dir});
  p.env["WLA3_BIN_DIR"] = testing::BinDir();
  auto r = testing::RunProcess(p, Deadline::InMillis(60000));
  if (!r.ok()) return r.status().ToString();
  return r->exit_code == 0 ? "" : r->output;
}

ProcessCluster::Options SecureOptions(const std::string& pki) {
  ProcessCluster::Options o;
  o.workers = 0;  // a secure worker's name is its identity: started by the test
  o.profile = "secure";
  o.env = {{"WLA3_SECURITY_DIR", pki}, {"WLA3_IDENTITY", "cli-1"}};
  o.coordinator_env = {{"WLA3_IDENTITY", "coordinator"}};
  return o;
}

// A participant in this process: plain (`identity` empty, profile local) or secure.
std::unique_ptr<dds::Participant> Probe(int domain, const std::string& pki,
                                        const std::string& identity) {
  dds::ParticipantOptions o;
  o.domain = domain;
  o.name = "probe";
  if (!identity.empty()) {
    o.profile = "secure";
    o.security_dir = pki;
    o.identity = identity;
  }
  auto p = dds::Participant::Create(o);
  EXPECT_TRUE(p.ok()) << p.status().ToString();
  return p.ok() ? std::move(*p) : nullptr;
}

// How many worker statuses a probe reads in `ms`.
int StatusesReadIn(dds::Participant& p, int64_t ms) {
  auto r =
      dds::Reader<ctl::WorkerStatusPubSubType>::Create(p, idl::kWorkerStatusTopic, LatestPerKey());
  EXPECT_TRUE(r.ok());
  if (!r.ok()) return -1;
  int n = 0;
  ctl::WorkerStatus s;
  const Deadline d = Deadline::InMillis(ms);
  while ((*r)->TakeWait(&s, d)) ++n;
  return n;
}

class SecureCluster : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_EQ(MakePki(pki_.path()), ""); }
  testing::TempDir pki_{"wla3-secure"};
};

TEST_F(SecureCluster, WithoutCertificatesNothingMatchesAndTheSameProbeOnThePlainProfileDoes) {
  ProcessCluster c(SecureOptions(pki_.path()));
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  ASSERT_TRUE(c.StartWorker("worker-1", {}, {{"WLA3_IDENTITY", "worker-1"}}).ok()) << c.Logs();
  ASSERT_TRUE(c.WaitForWorkers(1, "idle", Deadline::InMillis(30000))) << c.Logs();

  // An authenticated reader of its role reads the worker's status: the probe can pass.
  auto insider = Probe(c.domain(), pki_.path(), "cli-1");
  ASSERT_NE(insider, nullptr);
  EXPECT_GE(StatusesReadIn(*insider, 10000), 1);

  // A participant without certificates: no status, no match for its request writer,
  // and the CLI on the plain profile finds no coordinator.
  auto outsider = Probe(c.domain(), pki_.path(), "");
  ASSERT_NE(outsider, nullptr);
  EXPECT_EQ(StatusesReadIn(*outsider, 4000), 0);
  auto req = dds::Writer<ctl::ControlRequestPubSubType>::Create(
      *outsider, std::string(idl::kJobsService) + "/request",
      dds::TopicQos{.reliable = true, .transient_local = false, .history_depth = 64});
  ASSERT_TRUE(req.ok());
  EXPECT_FALSE((*req)->WaitForReaders(1, Deadline::InMillis(3000)));
  auto plain_cli = testing::Command(testing::BinPath("wla3"), {"--timeout-ms", "3000", "workers"});
  plain_cli.env = c.Env();
  plain_cli.env["WLA3_DDS_PROFILE"] = "local";
  plain_cli.env.erase("WLA3_SECURITY_DIR");
  auto r = testing::RunProcess(plain_cli, Deadline::InMillis(30000));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->exit_code, 3) << r->output;  // no coordinator reachable

  // The control: the same outsider probe against a plain cluster reads statuses.
  ProcessCluster plain(1);
  ASSERT_TRUE(plain.Start().ok()) << plain.Logs();
  auto plain_probe = Probe(plain.domain(), pki_.path(), "");
  ASSERT_NE(plain_probe, nullptr);
  EXPECT_GE(StatusesReadIn(*plain_probe, 10000), 1);
}

TEST_F(SecureCluster, AnIdentityOutsideItsRoleHasNoEffect) {
  ProcessCluster c(SecureOptions(pki_.path()));
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  ASSERT_TRUE(c.StartWorker("worker-1", {}, {{"WLA3_IDENTITY", "worker-1"}}).ok()) << c.Logs();
  ASSERT_TRUE(c.WaitForWorkers(1, "idle", Deadline::InMillis(30000))) << c.Logs();

  // DDS access control refuses the writers themselves.
  auto robot = Probe(c.domain(), pki_.path(), "robot-1");
  ASSERT_NE(robot, nullptr);
  auto chunks = dds::Writer<wla3_msgs::msg::ActionChunkPubSubType>::Create(
      *robot, idl::kActionChunkTopic, dds::TopicQos{.reliable = true, .history_depth = 8});
  EXPECT_FALSE(chunks.ok()) << "a robot identity may not publish action chunks";
  auto cli = Probe(c.domain(), pki_.path(), "cli-1");
  ASSERT_NE(cli, nullptr);
  EXPECT_FALSE(
      dds::Writer<ctl::AssignmentPubSubType>::Create(*cli, idl::kAssignmentTopic, LatestPerKey())
          .ok())
      << "a CLI identity may not publish assignments";
  auto policy = Probe(c.domain(), pki_.path(), "policy-1");
  ASSERT_NE(policy, nullptr);
  EXPECT_FALSE(dds::Writer<ctl::ControlRequestPubSubType>::Create(
                   *policy, std::string(idl::kJobsService) + "/request",
                   dds::TopicQos{.reliable = true, .history_depth = 64})
                   .ok())
      << "a policy identity may not submit jobs";

  // worker-1 may write statuses and reports, but only as itself: the coordinator drops
  // the ones that name worker-2 and logs who sent them.
  auto impostor = Probe(c.domain(), pki_.path(), "worker-1");
  ASSERT_NE(impostor, nullptr);
  dds::TopicQos status_qos = LatestPerKey();
  status_qos.liveliness_lease_ms = 3000;  // what the coordinator's reader asks of a worker
  auto status_w = dds::Writer<ctl::WorkerStatusPubSubType>::Create(
      *impostor, idl::kWorkerStatusTopic, status_qos);
  ASSERT_TRUE(status_w.ok()) << status_w.status().ToString();
  auto report_w = dds::Writer<ctl::AttemptReportPubSubType>::Create(*impostor, idl::kReportTopic,
                                                                    LatestPerKey());
  ASSERT_TRUE(report_w.ok()) << report_w.status().ToString();
  ASSERT_TRUE((*status_w)->WaitForReaders(1, Deadline::InMillis(10000))) << c.Logs();
  ctl::WorkerStatus s;
  s.worker_id("worker-2");
  s.version(1);
  s.host("elsewhere");
  s.cores(64);
  s.state("idle");
  s.rank(-1);
  s.started_ms(1);
  s.updated_ms(1);
  ASSERT_TRUE((*status_w)->Write(s).ok());
  ctl::AttemptReport rep;
  rep.attempt_id("job-1/0/1");
  rep.version(1);
  rep.worker_id("worker-2");
  rep.job_id("job-1");
  rep.state("succeeded");
  ASSERT_TRUE((*report_w)->Write(rep).ok());
  EXPECT_TRUE(c.coordinator()->WaitForOutput(
      "refused a worker status naming worker 'worker-2' from writer", Deadline::InMillis(10000)))
      << c.Logs();
  EXPECT_TRUE(c.coordinator()->WaitForOutput("authenticated as identity 'worker-1'",
                                             Deadline::InMillis(2000)))
      << c.Logs();
  EXPECT_TRUE(c.coordinator()->WaitForOutput("refused an attempt report naming worker 'worker-2'",
                                             Deadline::InMillis(5000)))
      << c.Logs();
  const auto listed = nlohmann::json::parse(c.CliJson({"workers"}), nullptr, false);
  ASSERT_TRUE(listed.contains("workers")) << listed.dump();
  const auto& workers = listed["workers"];
  ASSERT_EQ(workers.size(), 1u) << workers.dump();
  EXPECT_EQ(workers[0].value("id", ""), "worker-1");
}

}  // namespace
}  // namespace wla3

namespace wla3 {
namespace {

// A spec whose first stage reads `key: value`.
std::string WlamSpec(const std::string& key, const std::string& value) {
  return "version: 1\nname: hostile\npipeline:\n  - stage: wlam\n    max_attempts: 1\n"
         "    options:\n      steps: 1\n      " +
         key + ": " + value + "\n";
}

TEST(ConfinedSpecs, TheHostileCorpusIsRefusedAtSubmitAndNoneBecomesAJob) {
  testing::TempDir roots("wla3-roots");
  std::filesystem::create_directories(roots.File("data/episodes"));
  std::filesystem::create_directory_symlink("/etc", roots.File("data/out"));
  ProcessCluster::Options o = ProcessCluster::WithWorkers(1);
  o.coordinator_args = {"--data-root", roots.File("data")};
  o.worker_args = {"--data-root", roots.File("data")};
  ProcessCluster c(o);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  const std::pair<std::string, std::string> corpus[] = {
      {"data", "../../etc/passwd"},     {"data", "/etc"}, {"data", "/proc/self/environ"},
      {"data", roots.File("data/out")},  // a link in the data root leading out
      {"bin_dir", roots.File("data")},
  };
  int n = 0;
  for (const auto& [key, value] : corpus) {
    const std::string path = roots.File("hostile-" + std::to_string(n++) + ".yaml");
    std::ofstream(path) << WlamSpec(key, value);
    testing::RunResult r = c.Cli({"submit", path});
    EXPECT_EQ(r.exit_code, 4) << value << ": " << r.output;
    EXPECT_NE(r.output.find(path + ":8:"), std::string::npos) << r.output;
    EXPECT_TRUE(r.output.find("outside the data roots") != std::string::npos ||
                r.output.find("leaves the job's artifact folder") != std::string::npos ||
                r.output.find("not a job option") != std::string::npos)
        << r.output;
  }
  int rc = 0;
  const auto listed = nlohmann::json::parse(c.CliJson({"status"}, &rc), nullptr, false);
  EXPECT_EQ(listed.value("jobs", nlohmann::json::array()).size(), 0u) << listed.dump();
}

TEST(ConfinedSpecs, AWorkerRefusesALinkInTheArtifactsThatLeadsOut) {
  ProcessCluster c(1);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  // The job's folder holds a link out before its stage runs; the spec's text is clean.
  const std::string job = c.dir() + "/artifacts/job-1";
  std::filesystem::create_directories(job);
  std::filesystem::create_directory_symlink("/etc", job + "/link");
  const std::string path = c.dir() + "/linked.yaml";
  std::ofstream(path) << WlamSpec("data", "../link");
  testing::RunResult r = c.Cli({"submit", path, "--wait"}, 120000);
  EXPECT_EQ(r.exit_code, 1) << r.output;  // the job failed
  int rc = 0;
  const std::string status = c.CliJson({"status", "job-1"}, &rc);
  EXPECT_NE(status.find("leads to /etc"), std::string::npos) << status;
}

}  // namespace
}  // namespace wla3
