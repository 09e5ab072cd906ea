// Test support shared by wla3's unit, integration and fault tests: child processes
// that are always reaped, a DDS domain no concurrent test uses, temporary folders, and
// where the build put the binaries. Link `wla3_test_support`.
//
//   TempDir dir("coord");                                    // removed on destruction
//   int domain = UniqueDomain();                             // held until the test exits
//   ProcessOptions p = Command(BinPath("wla3-coordinator"),
//                              {"--db", dir.File("jobs.db"), "--artifacts", dir.path()});
//   p.env = {{"WLA3_DOMAIN", std::to_string(domain)}};
//   p.output_path = dir.File("coordinator.log");
//   auto coord = ChildProcess::Spawn(p);                     // Expected<unique_ptr<...>>
//   ASSERT_TRUE((*coord)->WaitForOutput("ready", Deadline::InMillis(10000)));
//   (*coord)->Kill9();                                       // or Terminate() (SIGTERM)
//   std::optional<int> rc = (*coord)->Wait(Deadline::InMillis(5000));
//
// Thread-safety: a ChildProcess is used from one thread. UniqueDomain() is thread-safe.
// Network namespaces for multi-host tests: tests/support/netns.sh (see its header).
#pragma once

#include <sys/types.h>

#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "wla3/common/clock.h"
#include "wla3/common/status.h"

namespace wla3::testing {

// Env WLA3_BIN_DIR (set by ctest for every wla3 test), else <build>/bin found from
// this test binary's own path (<build>/tests/<test>), else "./bin".
std::string BinDir();
// BinDir() + "/" + name.
std::string BinPath(const std::string& name);
// Env WLA3_REPO_DIR (set by ctest), else the current directory.
std::string RepoDir();

// A private DDS domain id (wla3/common/domain_lock.h) that no other process of this
// user on this machine holds: each call takes a claim that the OS releases when the
// process exits, so concurrent ctest -j runs never share a domain. Aborts (a broken
// test environment) when all are taken or the claims' folder is not private.
int UniqueDomain();

// Polls `pred` every `period_ms` until it holds or `timeout_ms` pass; its last answer.
bool WaitFor(const std::function<bool()>& pred, int64_t timeout_ms, int64_t period_ms = 20);

// A fresh folder under $TMPDIR (or /tmp), removed with its contents on destruction
// unless env WLA3_KEEP_TEST_DIRS is set (then its path is printed).
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "wla3-test");
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::string& path() const { return path_; }
  std::string File(const std::string& name) const { return path_ + "/" + name; }

 private:
  std::string path_;
};

struct ProcessOptions {
  std::string program;            // a path; REQUIRED
  std::vector<std::string> args;  // without argv[0]
  // Added to (or replacing in) the parent's environment.
  std::map<std::string, std::string> env;
  // stdout and stderr go (appended) to this file; empty: /dev/null.
  std::string output_path;
  std::string cwd;  // empty: the parent's
  // Run the program under `ip netns exec <netns>` (multi-host tests).
  std::string netns;
};

// ProcessOptions for `program args...`, everything else default.
inline ProcessOptions Command(std::string program, std::vector<std::string> args = {}) {
  ProcessOptions p;
  p.program = std::move(program);
  p.args = std::move(args);
  return p;
}

class ChildProcess {
 public:
  // Forks and execs. The child gets its own process group and is killed if the test
  // process dies (PR_SET_PDEATHSIG). Errors: InvalidArgument (no program), IoError.
  static Expected<std::unique_ptr<ChildProcess>> Spawn(const ProcessOptions& options);
  // If still running: SIGTERM, up to 3 s to exit, then SIGKILL to the process group;
  // reaps it.
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  pid_t pid() const { return pid_; }
  bool Running();
  void Kill9();      // SIGKILL to the child's process group
  void Terminate();  // SIGTERM to the child
  void Signal(int sig);
  // Waits for the exit up to `deadline`: the exit status, or 128 + signal number when
  // killed by a signal; nullopt if it is still running.
  std::optional<int> Wait(Deadline deadline);
  // Everything the child wrote so far (the output file).
  std::string Output() const;
  // Polls the output until it contains `needle`. False at the deadline or when the
  // child exited without writing it.
  bool WaitForOutput(const std::string& needle, Deadline deadline);
  const ProcessOptions& options() const { return options_; }

 private:
  explicit ChildProcess(ProcessOptions o) : options_(std::move(o)) {}
  ProcessOptions options_;
  pid_t pid_ = -1;
  std::optional<int> exit_;
};

// Spawns `options` and waits until its output contains `ready` (a service's "ready"
// line). Errors: as Spawn; Timeout, with the child's output, when it exited or the
// deadline passed first (the child is then stopped).
Expected<std::unique_ptr<ChildProcess>> SpawnReady(const ProcessOptions& options,
                                                   const std::string& ready, Deadline deadline);

struct RunResult {
  int exit_code = -1;  // 128 + signal when killed; 124 when it ran past the deadline
  std::string output;  // stdout + stderr
  double seconds = 0;  // wall time
};
// Runs a program to completion (killed at the deadline). Errors: as Spawn.
Expected<RunResult> RunProcess(ProcessOptions options, Deadline deadline);

}  // namespace wla3::testing
