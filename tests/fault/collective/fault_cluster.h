// A cluster of wla3_train_node processes for the collective fault tests: started one
// member at a time so that a test can kill, stop or cut one while the others train.
#pragma once

#include <map>
#include <string>
#include <vector>

#include "../../integration/collective/regress_runs.h"

namespace wla3::testing {

constexpr int kLeaseMs = 1000;

// Every member's flags come from `config` (RegressArgs); logs and params in `dir`.
struct Cluster {
  RegressConfig config;
  int domain = 0;
  std::string dir;
  Processes procs;
  std::map<int, pid_t> pids;

  explicit Cluster(RegressConfig c) : config(std::move(c)) {
    domain = TestDomain(config.name);
    dir = TempDir(config.name);
  }
  std::string Log(int m) const { return dir + "/m" + std::to_string(m) + ".log"; }
  void Start(int member) {
    pids[member] = procs.Start(RegressArgs(config, member, domain, dir), Log(member));
    ASSERT_GT(pids[member], 0);
  }
  int Wait(int member, int seconds) {
    return procs.Wait(pids[member], std::chrono::seconds(seconds));
  }
  // Waits for members 0 .. world - 1 (each up to `seconds`) and reads back what each
  // wrote: exit code, log, parameters, step lines.
  RegressRun Collect(int seconds) {
    RegressRun run;
    for (int m = 0; m < config.world; ++m) {
      run.exit_codes.push_back(Wait(m, seconds));
      run.logs.push_back(ReadAll(Log(m)));
      run.params.push_back(ReadFloats(dir + "/m" + std::to_string(m) + ".params"));
      run.steps.push_back(Lines(run.logs.back(), "step="));
    }
    return run;
  }
};

// The lease, a per-step sleep and a bounded collective wait: a run slow enough for a
// fault to land mid-run.
inline std::vector<std::string> SlowSteps(std::vector<std::string> extra = {}, int step_sleep_ms = 25) {
  std::vector<std::string> f = {"--lease-ms",      std::to_string(kLeaseMs),
                                "--step-sleep-ms", std::to_string(step_sleep_ms),
                                "--timeout-ms",    "4000"};
  f.insert(f.end(), extra.begin(), extra.end());
  return f;
}

// The wall time (t_ms) of the first logged step run by a world of `world` members; -1
// when none was.
inline int64_t FirstStepOnWorld(const std::vector<std::map<std::string, std::string>>& lines,
                         const std::string& world) {
  for (const auto& l : lines)
    if (l.at("world") == world) return std::stoll(l.at("t_ms"));
  return -1;
}

}  // namespace wla3::testing
