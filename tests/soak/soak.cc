// The soak: `regress` training jobs, one after another, over three workers of a real
// local cluster, while every 20 to 60 s (drawn from a seed) a random worker or the
// coordinator is killed with kill -9 and restarted. At the end it checks what a long-lived
// cluster must keep true, and prints its figures with one key=value summary line last:
//   - the history checker passes over every job (history_checker.h), and every job
//     succeeded with identical replicas (the checker's replica rule);
//   - no process of the cluster's domain is left once the cluster is stopped;
//   - no shared-memory file of a dead process is left once the next process has started:
//     collective rings of the domain, Fast DDS participant segments, and data-sharing
//     pools of the cluster's processes (told by the pid bits in their names) (Fast DDS ports are
//     reused by number and bounded per domain; they are counted, not required to go);
//   - the driver's own descriptors (but the test-domain locks it holds to exit, by design)
//     are back to their count before the cluster;
//   - the coordinator's resident memory, sampled after each restart's warm-up, stays
//     within 10 % of the first warm-up's.
//
// Usage (tests/soak/run builds it): wla3_soak [MINUTES=20] [SEED=1]
#include <dirent.h>
#include <sys/file.h>
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <string>
#include <thread>

#include "wla3/common/clock.h"
#include "wla3/common/domain_lock.h"
#include "wla3/common/file.h"
#include "wla3/testing/history_checker.h"
#include "wla3/testing/proc_status.h"
#include "wla3/testing/process_cluster.h"

namespace wla3 {
namespace {

using nlohmann::json;
using testing::ProcessCluster;

constexpr int kWorkers = 3;
// A job must fit between kills: the regress stage keeps no checkpoint, so a killed
// worker restarts its attempt from step 0 (300-2000 steps/s on a loaded 2-core host).
constexpr int kJobSteps = 5000;
constexpr int64_t kWarmupMs = 30000;          // a coordinator's RSS counts after this
constexpr int64_t kLastJobBoundMs = 600000;   // the job running at the end must end by then
constexpr int64_t kJanitorAgeS = 61;          // the oldest age either janitor waits for

std::set<std::string> ListDir(const std::string& dir) {
  std::set<std::string> out;
  if (DIR* d = opendir(dir.c_str())) {
    while (dirent* e = readdir(d))
      if (e->d_name[0] != '.') out.insert(e->d_name);
    closedir(d);
  }
  return out;
}

// This process's open descriptors, without the test-domain locks (UniqueDomain holds each
// domain it hands out until the process exits, by design).
int OpenDescriptors() {
  const auto dir = DomainLockDir();
  const std::string claims = dir.ok() ? *dir + "/" : "";
  int n = 0;
  for (const std::string& fd : ListDir("/proc/self/fd")) {
    char target[4096];
    const ssize_t len = readlink(("/proc/self/fd/" + fd).c_str(), target, sizeof(target) - 1);
    if (len > 0 && !claims.empty() && std::string(target, size_t(len)).rfind(claims, 0) == 0)
      continue;
    ++n;
  }
  return n;
}

// Processes whose environment names WLA3_DOMAIN=<domain>, other than this one.
std::vector<pid_t> ProcessesOfDomain(int domain) {
  const std::string needle = "WLA3_DOMAIN=" + std::to_string(domain);
  std::vector<pid_t> out;
  for (const std::string& name : ListDir("/proc")) {
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    const pid_t pid = std::stoi(name);
    if (pid == getpid()) continue;
    std::ifstream in("/proc/" + name + "/environ", std::ios::binary);
    std::string var;
    while (std::getline(in, var, '\0'))
      if (var == needle) {
        out.push_back(pid);
        break;
      }
  }
  return out;
}

std::string RegressSpec(int n) {
  return "version: 1\nname: soak-" + std::to_string(n) +
         "\nseed: " + std::to_string(n) +
         "\npipeline:\n  - stage: regress\n    world_size: " + std::to_string(kWorkers) +
         "\n    max_attempts: 20\n    options: {steps: " + std::to_string(kJobSteps) +
         ", hidden: 16, global_batch: 24, hash_every: 50, min_world: 2}\n";
}

struct Figures {
  int jobs = 0, jobs_succeeded = 0, coordinator_kills = 0, worker_kills = 0, attempts = 0;
  std::vector<std::string> broken;  // every failed check, one line each
  int64_t rss_warm_kib = 0, rss_max_kib = 0;
  int leftover_processes = 0, leftover_rings = 0, leftover_segments = 0,
      leftover_datasharing = 0, ports_of_domain = 0;
  int fds_before = 0, fds_after = 0;
};

class Soak {
 public:
  Soak(int64_t minutes, uint32_t seed) : minutes_(minutes), draw_(seed) {}

  Figures Run() {
    f_.fds_before = OpenDescriptors();
    const std::set<std::string> shm_before = ListDir("/dev/shm");
    int domain = 0;
    {
      ProcessCluster::Options o = ProcessCluster::WithWorkers(kWorkers);
      o.coordinator_args = {"--adopt-grace-ms", "30000"};
      ProcessCluster c(o);
      domain = c.domain();
      if (Status s = c.Start(); !s.ok()) {
        f_.broken.push_back("the cluster did not start: " + s.ToString() + "\n" + c.Logs());
        return f_;
      }
      NotePids(c);
      Drive(c);
      CheckHistory(c);
      std::printf("cluster logs in %s (removed with it)\n", c.dir().c_str());
    }
    CheckLeftovers(domain, shm_before);
    f_.fds_after = OpenDescriptors();
    if (f_.fds_after != f_.fds_before)
      f_.broken.push_back("the driver holds " + std::to_string(f_.fds_after) +
                          " descriptors after the cluster, " + std::to_string(f_.fds_before) +
                          " before");
    return f_;
  }

 private:
  json JobStatus(ProcessCluster& c, const std::string& id) {
    int rc = 0;
    json j = json::parse(c.CliJson({"status", id}, &rc), nullptr, false);
    return j.is_discarded() ? json::object() : j;
  }

  bool Submit(ProcessCluster& c) {
    const std::string path = c.dir() + "/soak-" + std::to_string(f_.jobs + 1) + ".yaml";
    std::ofstream(path) << RegressSpec(f_.jobs + 1);
    auto r = c.Cli({"submit", path});
    if (r.exit_code != 0) {  // retried at the next poll: the coordinator may be down
      if (r.output != last_submit_error_)
        std::printf("%6.0f s  submit failed (exit %d): %s\n", Elapsed(), r.exit_code,
                    r.output.c_str());
      last_submit_error_ = r.output;
      return false;
    }
    std::string id = r.output.substr(0, r.output.find_first_of(" \n"));
    accepted_.insert(id);
    current_ = id;
    ++f_.jobs;
    std::printf("%6.0f s  submitted %s\n", Elapsed(), id.c_str());
    return true;
  }

  double Elapsed() const { return double(MonotonicNanos() - t0_) / 1e9; }

  // Polls the current job (submitting the next when it ends) and samples the
  // coordinator's RSS, for `ms`.
  void Tend(ProcessCluster& c, int64_t ms, bool submit_more) {
    const Deadline until = Deadline::InMillis(ms);
    while (!until.Expired()) {
      if (current_.empty()) {
        if (submit_more) Submit(c);
      } else {
        const json st = JobStatus(c, current_);
        const std::string state = st.value("state", "");
        if (MonotonicNanos() - last_progress_ > 30'000'000'000 && st.contains("stages")) {
          last_progress_ = MonotonicNanos();
          const json& stage = st["stages"][0];
          std::printf("%6.0f s  %s %s, step %lld of %lld, %zu attempts\n", Elapsed(),
                      current_.c_str(), stage.value("state", "").c_str(),
                      (long long)stage.value("step", int64_t(0)),
                      (long long)stage.value("total", int64_t(0)),
                      st.value("attempts", json::array()).size());
        }
        if (state == "succeeded" || state == "failed" || state == "cancelled") {
          std::printf("%6.0f s  %s %s\n", Elapsed(), current_.c_str(), state.c_str());
          if (state == "succeeded") ++f_.jobs_succeeded;
          current_.clear();
          if (!submit_more) return;
          continue;
        }
      }
      if (MonotonicNanos() - coordinator_started_ > kWarmupMs * 1000000) {
        const int64_t rss = std::max<int64_t>(0, testing::RssKiB(c.coordinator()->pid()));
        if (f_.rss_warm_kib == 0) f_.rss_warm_kib = rss;
        f_.rss_max_kib = std::max(f_.rss_max_kib, rss);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
    }
  }

  void Drive(ProcessCluster& c) {
    t0_ = coordinator_started_ = MonotonicNanos();
    std::uniform_int_distribution<int> gap_s(20, 60), victim(0, kWorkers);
    const Deadline end = Deadline::InMillis(minutes_ * 60000);
    while (!end.Expired()) {
      Tend(c, std::min<int64_t>(gap_s(draw_) * 1000, int64_t(end.Remaining().count() / 1000000)),
           true);
      if (end.Expired()) break;
      const int v = victim(draw_);
      if (v == 0) {
        c.KillCoordinator();
        ++f_.coordinator_kills;
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        if (auto s = c.StartCoordinator(); !s.ok()) {
          f_.broken.push_back("coordinator restart " + std::to_string(f_.coordinator_kills) +
                              " failed: " + s.ToString());
          return;
        }
        coordinator_started_ = MonotonicNanos();
        NotePids(c);
        std::printf("%6.0f s  killed and restarted the coordinator\n", Elapsed());
      } else {
        const std::string name = "w" + std::to_string(v);
        c.worker(name)->Kill9();
        c.worker(name)->Wait(Deadline::InMillis(10000));
        ++f_.worker_kills;
        std::this_thread::sleep_for(std::chrono::milliseconds(500));
        if (auto s = c.StartWorker(name); !s.ok()) {
          f_.broken.push_back("worker " + name + " restart failed: " + s.ToString());
          return;
        }
        NotePids(c);
        std::printf("%6.0f s  killed and restarted %s\n", Elapsed(), name.c_str());
      }
    }
    Tend(c, kLastJobBoundMs, false);
    if (!current_.empty())
      f_.broken.push_back(current_ + " did not end within " +
                          std::to_string(kLastJobBoundMs / 1000) + " s of the soak's end");
  }

  // The low 16 bits of the pid of every process the cluster ran: Fast DDS writes them
  // into bytes 4..5 of its participants' GUID prefixes, which name its data-sharing
  // pools, so that pools of other processes on the host are not counted as ours.
  void NotePids(ProcessCluster& c) {
    if (c.coordinator() != nullptr) pids_.insert(uint16_t(c.coordinator()->pid()));
    for (int i = 1; i <= kWorkers; ++i)
      if (auto* w = c.worker("w" + std::to_string(i))) pids_.insert(uint16_t(w->pid()));
  }

  // The pid bits of a pool "fast_datasharing_01.0f.XX.XX.LO.HI.…", or -1.
  static int PoolPid(const std::string& name) {
    const std::string prefix = "fast_datasharing_";
    if (name.size() < prefix.size() + 17) return -1;
    const std::string lo = name.substr(prefix.size() + 12, 2),
                      hi = name.substr(prefix.size() + 15, 2);
    char* end = nullptr;
    const long l = std::strtol(lo.c_str(), &end, 16), h = std::strtol(hi.c_str(), &end, 16);
    return int(l | (h << 8));
  }

  void CheckHistory(ProcessCluster& c) {
    auto history = testing::ReadHistory(c.dir() + "/jobs.db");
    if (!history.ok()) {
      f_.broken.push_back("history unreadable: " + history.status().ToString());
      return;
    }
    for (const auto& j : history->jobs) f_.attempts += int(j.attempts.size());
    for (const std::string& b : testing::CheckHistory(*history, {.accepted_jobs = accepted_}))
      f_.broken.push_back("history: " + b);
    if (f_.jobs_succeeded != f_.jobs)
      f_.broken.push_back(std::to_string(f_.jobs - f_.jobs_succeeded) + " of " +
                          std::to_string(f_.jobs) + " jobs did not succeed");
  }

  void CheckLeftovers(int domain, const std::set<std::string>& before) {
    f_.leftover_processes = int(ProcessesOfDomain(domain).size());
    if (f_.leftover_processes > 0)
      f_.broken.push_back(std::to_string(f_.leftover_processes) +
                          " processes of domain " + std::to_string(domain) + " outlived the cluster");
    // The janitors run when a process starts and skip files younger than their age
    // bound: wait that long, then start one worker, as the next job on this host would.
    std::printf("waiting %lld s, then starting one worker, whose janitors run\n",
                (long long)kJanitorAgeS);
    std::this_thread::sleep_for(std::chrono::seconds(kJanitorAgeS));
    {
      ProcessCluster::Options o = ProcessCluster::WithWorkers(1);
      ProcessCluster next(o);
      if (Status s = next.Start(); !s.ok())
        f_.broken.push_back("the next cluster did not start: " + s.ToString());
      // One training job, so that the worker's collective transport starts as well.
      std::ofstream(next.dir() + "/one.yaml")
          << "version: 1\nname: one\npipeline:\n  - stage: regress\n    world_size: 1\n"
             "    options: {steps: 10, hidden: 4, global_batch: 4}\n";
      next.Cli({"submit", next.dir() + "/one.yaml"});
      next.Cli({"watch", "--no-tty", "job-1"}, 60000);
    }
    const std::string ring_prefix = "wla3c." + std::to_string(domain) + ".";
    const int first_port = 7400 + 250 * domain, last_port = first_port + 249;
    for (const std::string& name : ListDir("/dev/shm")) {
      if (before.count(name)) continue;
      const std::string path = "/dev/shm/" + name;
      if (name.rfind(ring_prefix, 0) == 0) {
        ++f_.leftover_rings;
      } else if (name.rfind("fastrtps_port", 0) == 0) {
        const int port = std::atoi(name.c_str() + 13);
        if (port >= first_port && port <= last_port && name.find('_', 13) == std::string::npos)
          ++f_.ports_of_domain;
      } else if (name.rfind("fastrtps_", 0) == 0 && name.size() == 25) {
        if (NobodyHoldsLock(path + "_el")) ++f_.leftover_segments;  // its owner is dead
      } else if (name.rfind("fast_datasharing_", 0) == 0) {
        const int pid = PoolPid(name);
        if (pid >= 0 && pids_.count(uint16_t(pid))) ++f_.leftover_datasharing;
      }
    }
    if (f_.leftover_rings > 0)
      f_.broken.push_back(std::to_string(f_.leftover_rings) + " collective rings of domain " +
                          std::to_string(domain) + " left in /dev/shm");
    if (f_.leftover_segments > 0)
      f_.broken.push_back(std::to_string(f_.leftover_segments) +
                          " Fast DDS segments of dead processes left in /dev/shm");
    if (f_.leftover_datasharing > 0)
      f_.broken.push_back(std::to_string(f_.leftover_datasharing) +
                          " Fast DDS data-sharing pools made during the soak left in /dev/shm");
  }

  int64_t minutes_;
  std::mt19937 draw_;
  Figures f_;
  std::set<std::string> accepted_;
  std::set<uint16_t> pids_;
  std::string current_, last_submit_error_;
  int64_t t0_ = 0, coordinator_started_ = 0, last_progress_ = 0;
};

}  // namespace
}  // namespace wla3

int main(int argc, char** argv) {
  const int64_t minutes = argc > 1 ? std::atoll(argv[1]) : 20;
  const uint32_t seed = argc > 2 ? uint32_t(std::atoll(argv[2])) : 1;
  if (minutes < 1) {
    std::fprintf(stderr, "usage: wla3_soak [MINUTES>=1] [SEED]\n");
    return 2;
  }
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  std::printf("soak: %lld min, seed %u, %d workers\n", (long long)minutes, seed,
              wla3::kWorkers);
  const int64_t t0 = wla3::MonotonicNanos();
  wla3::Soak soak(minutes, seed);
  const wla3::Figures f = soak.Run();
  const double rss_ratio = f.rss_warm_kib > 0 ? double(f.rss_max_kib) / f.rss_warm_kib : 0;
  std::vector<std::string> broken = f.broken;
  if (f.rss_warm_kib == 0) broken.push_back("the coordinator's RSS was never sampled");
  if (rss_ratio > 1.10)
    broken.push_back("the coordinator's RSS grew to " + std::to_string(rss_ratio) +
                     " times its warm value");
  for (const auto& b : broken) std::printf("BROKEN: %s\n", b.c_str());
  std::printf(
      "soak_minutes=%lld seed=%u wall_s=%.0f jobs=%d succeeded=%d attempts=%d "
      "coordinator_kills=%d worker_kills=%d rss_warm_kib=%lld rss_max_kib=%lld "
      "rss_ratio=%.3f leftover_processes=%d leftover_rings=%d leftover_segments=%d "
      "leftover_datasharing=%d ports_of_domain=%d fds_before=%d fds_after=%d broken=%zu\n",
      (long long)minutes, seed, double(wla3::MonotonicNanos() - t0) / 1e9, f.jobs,
      f.jobs_succeeded, f.attempts, f.coordinator_kills, f.worker_kills,
      (long long)f.rss_warm_kib, (long long)f.rss_max_kib, rss_ratio, f.leftover_processes,
      f.leftover_rings, f.leftover_segments, f.leftover_datasharing, f.ports_of_domain,
      f.fds_before, f.fds_after, broken.size());
  return broken.empty() ? 0 : 1;
}
