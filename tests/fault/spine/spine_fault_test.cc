// Faults across real processes: kill -9 of the coordinator and of workers, SIGTERM
// drains, and several "hosts" in network namespaces with a discovery server.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <thread>

#include "cluster_queries.h"
#include "wla3/testing/history_checker.h"
#include "wla3/testing/process_cluster.h"

namespace wla3 {
namespace {

using nlohmann::json;
using testing::JobStatus;
using testing::ProcessCluster;
using testing::RepoDir;
using testing::WaitForStep;

// The crash loop's kills, and the steps of its job. The kills follow the job's progress,
// not the clock: a fast host trained these steps in 17 s, a loaded one takes 120 s.
constexpr int kCrashLoopKills = 4;
constexpr int kCrashLoopSteps = 500000;

std::string WriteFile(const std::string& dir, const std::string& name, const std::string& text) {
  std::string path = dir + "/" + name;
  std::ofstream(path) << text;
  return path;
}

// A doctor that takes rounds * interval ms and checkpoints every round.
std::string SlowDoctor(const std::string& name, int world, int rounds, int interval_ms) {
  return "version: 1\nname: " + name +
         "\npipeline:\n  - stage: doctor\n    world_size: " + std::to_string(world) +
         "\n    max_attempts: 3\n    options:\n      rounds: " + std::to_string(rounds) +
         "\n      gemm_n: 32\n      ping_count: 2\n"
         "      payload_bytes: 1024\n      bandwidth_messages: 1\n      round_interval_ms: " +
         std::to_string(interval_ms) + "\n";
}

// The store's history holds every guarantee (history_checker.h); read while the
// coordinator runs.
void ExpectAGoodHistory(ProcessCluster& c, const std::set<std::string>& accepted) {
  auto history = testing::ReadHistory(c.dir() + "/jobs.db");
  ASSERT_TRUE(history.ok()) << history.status().ToString();
  for (const auto& broken :
       testing::CheckHistory(*history, {.accepted_jobs = accepted, .job_bound_ms = 180000}))
    ADD_FAILURE() << broken;
}

TEST(SpineFault, CoordinatorKill9AndRestartLosesAndDuplicatesNothing) {
  ProcessCluster c(2);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  // job-1 runs on one worker; job-2 needs both and so waits behind it.
  auto a = c.Cli({"submit", WriteFile(c.dir(), "a.yaml", SlowDoctor("a", 1, 40, 150))});
  ASSERT_EQ(a.exit_code, 0) << a.output;
  auto b = c.Cli({"submit", WriteFile(c.dir(), "b.yaml", SlowDoctor("b", 2, 3, 0))});
  ASSERT_EQ(b.exit_code, 0) << b.output;
  ASSERT_TRUE(WaitForStep(c, "job-1", 3, Deadline::InMillis(30000))) << c.Logs();
  c.KillCoordinator();
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ASSERT_TRUE(c.StartCoordinator().ok()) << c.Logs();
  // Both jobs are still there, with their states.
  int rc = 0;
  const std::string listed = c.CliJson({"status"}, &rc);
  json list = testing::ParseJsonOrEmpty(listed);
  ASSERT_EQ(list["jobs"].size(), 2u) << "exit " << rc << ": " << listed << c.Logs();
  EXPECT_EQ(JobStatus(c, "job-1")["state"], "running");
  auto w1 = c.Cli({"watch", "--no-tty", "job-1"}, 120000);
  EXPECT_EQ(w1.exit_code, 0) << w1.output << c.Logs();
  auto w2 = c.Cli({"watch", "--no-tty", "job-2"}, 120000);
  EXPECT_EQ(w2.exit_code, 0) << w2.output << c.Logs();
  json st = JobStatus(c, "job-1");
  // The running attempt was adopted (its worker kept going), not run again.
  ASSERT_EQ(st["attempts"].size(), 1u) << st.dump(2);
  EXPECT_EQ(st["attempts"][0]["state"], "succeeded");
  EXPECT_EQ(st["result"]["stages"][0]["result"]["ranks"][0]["rounds"], 40);
  const std::string final_list = c.CliJson({"status"}, &rc);
  list = testing::ParseJsonOrEmpty(final_list);
  EXPECT_EQ(list["jobs"].size(), 2u) << "exit " << rc << ": " << final_list;  // no duplicate
  ExpectAGoodHistory(c, {"job-1", "job-2"});
}

TEST(SpineFault, Kill9OfABusyWorkerIsNoticedWithinTheLeaseAndRescheduled) {
  ProcessCluster::Options o;
  o.workers = 2;
  o.lease_ms = 3000;  // the default lease: the coordinator must notice within 5 s
  ProcessCluster c(o);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  auto sub = c.Cli({"submit", WriteFile(c.dir(), "k.yaml", SlowDoctor("k", 1, 40, 150))});
  ASSERT_EQ(sub.exit_code, 0) << sub.output;
  ASSERT_TRUE(WaitForStep(c, "job-1", 4, Deadline::InMillis(30000))) << c.Logs();
  json st = JobStatus(c, "job-1");
  std::string victim = st["attempts"][0]["ranks"][0]["worker"];
  int64_t killed_ms = WallMillis();
  c.worker(victim)->Kill9();
  auto watch = c.Cli({"watch", "--no-tty", "job-1"}, 120000);
  ASSERT_EQ(watch.exit_code, 0) << watch.output << c.Logs();
  st = JobStatus(c, "job-1");
  ASSERT_EQ(st["attempts"].size(), 2u) << st.dump(2);
  EXPECT_EQ(st["attempts"][0]["state"], "lost");
  EXPECT_LE(st["attempts"][0]["ended_ms"].get<int64_t>() - killed_ms, 5000)
      << "the coordinator took longer than 5 s to notice";
  EXPECT_EQ(st["attempts"][1]["state"], "succeeded");
  EXPECT_NE(st["attempts"][1]["ranks"][0]["worker"], victim);
  // The second attempt resumed from the first one's last checkpoint.
  auto logs = c.Cli({"logs", "job-1"});
  EXPECT_NE(logs.output.find("resuming from step"), std::string::npos) << logs.output;
  EXPECT_LT(st["result"]["stages"][0]["result"]["ranks"][0]["rounds"].get<int>(), 40);
  ExpectAGoodHistory(c, {"job-1"});
}

TEST(SpineFault, SigtermDrainsAWorkerAndItsAttemptMovesOn) {
  ProcessCluster::Options o;
  o.workers = 0;
  ProcessCluster c(o);
  ASSERT_TRUE(c.StartCoordinator().ok()) << c.Logs();
  ASSERT_TRUE(c.StartWorker("w1", {"--drain-timeout-ms", "300"}).ok()) << c.Logs();
  auto sub = c.Cli({"submit", WriteFile(c.dir(), "d.yaml", SlowDoctor("d", 1, 30, 100))});
  ASSERT_EQ(sub.exit_code, 0) << sub.output;
  ASSERT_TRUE(WaitForStep(c, "job-1", 2, Deadline::InMillis(30000))) << c.Logs();
  ASSERT_TRUE(c.StartWorker("w2").ok()) << c.Logs();
  c.worker("w1")->Terminate();
  auto rc = c.worker("w1")->Wait(Deadline::InMillis(15000));
  ASSERT_TRUE(rc.has_value()) << "worker did not exit after SIGTERM";
  EXPECT_EQ(*rc, 0);
  auto watch = c.Cli({"watch", "--no-tty", "job-1"}, 120000);
  ASSERT_EQ(watch.exit_code, 0) << watch.output << c.Logs();
  json st = JobStatus(c, "job-1");
  ASSERT_EQ(st["attempts"].size(), 2u) << st.dump(2);
  EXPECT_EQ(st["attempts"][0]["state"], "handed_back");
  EXPECT_EQ(st["stages"][0]["attempts_used"], 0);  // a drain is not the stage's failure
  ExpectAGoodHistory(c, {"job-1"});
}

// A coordinator in a crash loop: killed (kill -9) kCrashLoopKills times while a two-worker
// training job runs, once in each of equal shares of its steps, at a point of the share
// drawn from a fixed seed, at least 1 s after the last restart, and restarted on the same
// jobs.db 0.3 s later. The workers train on through each outage and report to
// the next coordinator, which adopts their attempt; the job ends succeeded, its replicas
// agree, and the history holds every guarantee.
TEST(SpineFault, CoordinatorInACrashLoopWhileTrainingTheJobCompletes) {
  ProcessCluster::Options o = ProcessCluster::WithWorkers(2);
  // Adoption is what this test checks, not how fast it is: on a loaded host a restarted
  // coordinator's discovery of the workers can take longer than the default grace (twice
  // the lease), and a running attempt would be declared lost.
  o.coordinator_args = {"--adopt-grace-ms", "30000"};
  ProcessCluster c(o);
  ASSERT_TRUE(c.Start().ok()) << c.Logs();
  const std::string spec =
      "version: 1\nname: crash-loop\nseed: 5\npipeline:\n"
      "  - stage: regress\n    world_size: 2\n    max_attempts: 5\n"
      "    options: {steps: " +
      std::to_string(kCrashLoopSteps) + ", hidden: 16, global_batch: 16, hash_every: 50}\n";
  auto sub = c.Cli({"submit", WriteFile(c.dir(), "loop.yaml", spec)});
  ASSERT_EQ(sub.exit_code, 0) << sub.output;
  ASSERT_TRUE(WaitForStep(c, "job-1", 1, Deadline::InMillis(30000))) << c.Logs();
  std::mt19937 draw(7);
  std::uniform_real_distribution<double> within_share(0.1, 0.9);
  const Deadline bound = Deadline::InMillis(240000);
  const int share = kCrashLoopSteps / (kCrashLoopKills + 1);
  int kills = 0;
  std::string state;
  auto ended = [&] { return state == "succeeded" || state == "failed" || state == "cancelled"; };
  while (!bound.Expired() && kills < kCrashLoopKills) {
    const int64_t kill_at = int64_t(share) * kills + int64_t(within_share(draw) * share);
    const Deadline settled = Deadline::InMillis(1000);
    int64_t step = 0;
    while (!bound.Expired()) {
      json st = JobStatus(c, "job-1");
      state = st.value("state", "");
      if (st.contains("stages")) step = std::max<int64_t>(step, st["stages"][0].value("step", 0));
      if (ended() || (step >= kill_at && settled.Expired())) break;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    if (ended() || bound.Expired()) break;
    c.KillCoordinator();
    ++kills;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    ASSERT_TRUE(c.StartCoordinator().ok()) << "restart " << kills << "\n" << c.Logs();
  }
  while (!bound.Expired() && !ended()) {
    state = JobStatus(c, "job-1").value("state", "");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  ASSERT_EQ(state, "succeeded") << "after " << kills << " kills\n" << c.Logs();
  std::printf("coordinator killed %d times while the job trained\n", kills);
  EXPECT_EQ(kills, kCrashLoopKills) << "the job ended before the loop had finished killing";
  json st = JobStatus(c, "job-1");
  // Each new coordinator adopted the running attempt from its workers' reports: it was
  // never declared lost and run again.
  ASSERT_EQ(st["attempts"].size(), 1u) << st.dump(2);
  EXPECT_EQ(st["attempts"][0]["state"], "succeeded");
  EXPECT_EQ(st["result"]["stages"][0]["result"]["ranks"].size(), 2u) << st.dump(2);
  ExpectAGoodHistory(c, {"job-1"});
}

// Coordinator, discovery server and two workers in four network namespaces (four
// "hosts": no shared memory), over the `lan` profile.
TEST(SpineFault, DoctorAcrossNetworkNamespacesWithADiscoveryServer) {
  std::string netns = RepoDir() + "/tests/support/netns.sh";
  auto check = testing::RunProcess(testing::Command(netns, {"check"}), Deadline::InMillis(10000));
  ASSERT_TRUE(check.ok());
  if (check->exit_code != 0) GTEST_SKIP() << "network namespaces not permitted: " << check->output;
  testing::TempDir dir("wla3-netns");
  int domain = testing::UniqueDomain();
  int subnet = domain;  // 100..229: unique while this test holds the domain
  std::string prefix = "w3n" + std::to_string(domain);
  auto up =
      testing::RunProcess(testing::Command(netns, {"up", prefix, std::to_string(subnet), "4"}),
                          Deadline::InMillis(20000));
  ASSERT_TRUE(up.ok() && up->exit_code == 0) << (up.ok() ? up->output : up.status().ToString());
  struct Down {
    std::string netns, prefix;
    ~Down() {
      (void)testing::RunProcess(testing::Command(netns, {"down", prefix}),
                                Deadline::InMillis(20000));
    }
  } down{netns, prefix};
  auto addr = [&](int i) {
    return "10.231." + std::to_string(subnet) + "." + std::to_string(i + 1);
  };
  auto host = [&](int i) { return prefix + "-h" + std::to_string(i); };
  std::string server = addr(0) + ":11811";
  auto env = [&](int i) {
    return std::map<std::string, std::string>{{"WLA3_DOMAIN", std::to_string(domain)},
                                              {"WLA3_DDS_PROFILE", "lan"},
                                              {"WLA3_DISCOVERY_SERVER", server},
                                              {"WLA3_DDS_INTERFACES", addr(i) + ",127.0.0.1"},
                                              {"WLA3_LEASE_MS", "3000"}};
  };
  std::vector<std::unique_ptr<testing::ChildProcess>> procs;
  auto spawn = [&](int i, std::string program, std::vector<std::string> args, std::string log) {
    testing::ProcessOptions p;
    p.program = std::move(program);
    p.args = std::move(args);
    p.env = env(i);
    p.netns = host(i);
    p.output_path = dir.File(log);
    auto c = testing::ChildProcess::Spawn(p);
    EXPECT_TRUE(c.ok());
    procs.push_back(std::move(*c));
    return procs.back().get();
  };
  auto* ds = spawn(0, "/usr/bin/fastdds", {"discovery", "-i", "0", "-l", addr(0), "-p", "11811"},
                   "discovery.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  auto* coord =
      spawn(1, testing::BinPath("wla3-coordinator"),
            {"--db", dir.File("jobs.db"), "--artifacts", dir.File("art")}, "coordinator.log");
  ASSERT_TRUE(coord->WaitForOutput("ready:", Deadline::InMillis(20000))) << coord->Output();
  spawn(2, testing::BinPath("wla3-worker"), {"--name", "w1"}, "w1.log");
  spawn(3, testing::BinPath("wla3-worker"), {"--name", "w2"}, "w2.log");
  auto logs = [&] {
    std::string out = "discovery:\n" + ds->Output();
    for (auto& p : procs) out += "--- " + p->options().output_path + "\n" + p->Output();
    return out;
  };
  auto cli = [&](std::vector<std::string> args, int64_t ms) {
    testing::ProcessOptions p;
    p.program = testing::BinPath("wla3");
    p.args = std::move(args);
    p.env = env(0);  // the CLI runs on the discovery server's host
    p.netns = host(0);
    auto r = testing::RunProcess(p, Deadline::InMillis(ms));
    return r.ok() ? *r : testing::RunResult{-1, r.status().ToString(), 0};
  };
  Deadline d = Deadline::InMillis(30000);
  int alive = 0;
  while (!d.Expired()) {
    auto r = cli({"--json", "workers"}, 15000);
    json w = testing::ParseJsonOrEmpty(r.output);
    alive = 0;
    for (const auto& x : w.value("workers", json::array()))
      alive += x.value("alive", false) ? 1 : 0;
    if (alive == 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  ASSERT_EQ(alive, 2) << logs();
  auto sub = cli({"submit", RepoDir() + "/deploy/jobs/doctor.yaml"}, 20000);
  ASSERT_EQ(sub.exit_code, 0) << sub.output << logs();
  auto watch = cli({"watch", "--no-tty", "job-1"}, 120000);
  ASSERT_EQ(watch.exit_code, 0) << watch.output << logs();
  json st = testing::ParseJsonOrEmpty(cli({"--json", "status", "job-1"}, 20000).output);
  const json& ranks = st["result"]["stages"][0]["result"]["ranks"];
  ASSERT_EQ(ranks.size(), 2u) << st.dump(2);
  for (const auto& row : ranks) EXPECT_GT(row["bandwidth_MBps"].get<double>(), 0);
  for (auto& p : procs) p->Kill9();  // before the namespaces go
}

}  // namespace
}  // namespace wla3
