#include "wla3/testing/support.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <mutex>
#include <sstream>
#include <thread>

#include "wla3/common/check.h"
#include "wla3/common/domain_lock.h"
#include "wla3/common/file.h"

extern char** environ;

namespace wla3::testing {

std::string BinDir() {
  const char* d = std::getenv("WLA3_BIN_DIR");
  if (d && *d) return d;
  // Test binaries live in <build>/tests, the programs in <build>/bin.
  if (const std::string self = ExecutableDir(); !self.empty()) {
    const std::filesystem::path bin = std::filesystem::path(self).parent_path() / "bin";
    std::error_code ec;
    if (std::filesystem::is_directory(bin, ec)) return bin.string();
  }
  return "./bin";
}

std::string BinPath(const std::string& name) { return BinDir() + "/" + name; }

std::string RepoDir() {
  const char* d = std::getenv("WLA3_REPO_DIR");
  return d && *d ? d : std::filesystem::current_path().string();
}

bool WaitFor(const std::function<bool()>& pred, int64_t timeout_ms, int64_t period_ms) {
  const Deadline d = Deadline::InMillis(timeout_ms);
  while (!d.Expired()) {
    if (pred()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(period_ms));
  }
  return pred();
}

int UniqueDomain() {
  static std::mutex mu;
  static std::vector<DomainLock> held;  // each claim lasts until the test process exits
  std::lock_guard<std::mutex> lock(mu);
  // The registry deploy/cluster.sh claims its cluster's domain in, for the cluster's
  // lifetime, so that no test joins a running experiment's domain.
  auto claim = DomainLock::TakeFree(static_cast<uint64_t>(::getpid()));
  WLA3_CHECK(claim.ok()) << claim.status().ToString();
  held.push_back(std::move(claim).value());
  return held.back().domain();
}

TempDir::TempDir(const std::string& prefix) {
  const char* base = std::getenv("TMPDIR");
  std::string tmpl = std::string(base && *base ? base : "/tmp") + "/" + prefix + "-XXXXXX";
  std::vector<char> buf(tmpl.begin(), tmpl.end());
  buf.push_back('\0');
  char* p = ::mkdtemp(buf.data());
  WLA3_CHECK(p != nullptr) << "mkdtemp " << tmpl << ": " << std::strerror(errno);
  path_ = p;
}

TempDir::~TempDir() {
  if (std::getenv("WLA3_KEEP_TEST_DIRS")) {
    std::cerr << "keeping test dir " << path_ << "\n";
    return;
  }
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

Expected<std::unique_ptr<ChildProcess>> ChildProcess::Spawn(const ProcessOptions& options) {
  if (options.program.empty()) return Status::InvalidArgument("ProcessOptions::program is empty");
  std::vector<std::string> argv_s;
  if (!options.netns.empty()) {
    argv_s = {"/usr/sbin/ip", "netns", "exec", options.netns};
    if (::access(argv_s[0].c_str(), X_OK) != 0) argv_s[0] = "/sbin/ip";
  }
  argv_s.push_back(options.program);
  for (const auto& a : options.args) argv_s.push_back(a);
  // Everything the child needs is prepared before fork: after it, only
  // async-signal-safe calls are allowed (the parent has DDS threads).
  std::map<std::string, std::string> env;
  for (char** e = environ; *e; ++e) {
    const char* eq = std::strchr(*e, '=');
    if (eq) env[std::string(*e, size_t(eq - *e))] = eq + 1;
  }
  for (const auto& [k, v] : options.env) env[k] = v;
  std::vector<std::string> env_s;
  for (const auto& [k, v] : env) env_s.push_back(k + "=" + v);
  std::vector<char*> argv, envp;
  for (auto& s : argv_s) argv.push_back(s.data());
  argv.push_back(nullptr);
  for (auto& s : env_s) envp.push_back(s.data());
  envp.push_back(nullptr);
  int out_fd = ::open(options.output_path.empty() ? "/dev/null" : options.output_path.c_str(),
                      O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (out_fd < 0)
    return Status::IoError("cannot open " + options.output_path + ": " + std::strerror(errno));
  pid_t parent = ::getpid();
  pid_t pid = ::fork();
  if (pid < 0) {
    ::close(out_fd);
    return Status::IoError(std::string("fork: ") + std::strerror(errno));
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    ::dup2(out_fd, STDOUT_FILENO);
    ::dup2(out_fd, STDERR_FILENO);
    // Only write(2) from here on: it is async-signal-safe.
    auto say = [](const char* a, const char* b) {
      (void)!::write(STDERR_FILENO, a, std::strlen(a));
      (void)!::write(STDERR_FILENO, b, std::strlen(b));
      (void)!::write(STDERR_FILENO, "\n", 1);
    };
    if (::getppid() != parent) {
      say("ChildProcess: parent died before the child started: ", argv[0]);
      ::_exit(125);
    }
    int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, STDIN_FILENO);
    if (!options.cwd.empty() && ::chdir(options.cwd.c_str()) != 0) {
      say("ChildProcess: cannot chdir to ", options.cwd.c_str());
      ::_exit(126);
    }
    ::execve(argv[0], argv.data(), envp.data());
    say("ChildProcess: execve failed: ", argv[0]);
    say("  errno: ", std::strerror(errno));
    ::_exit(127);
  }
  ::close(out_fd);
  ::setpgid(pid, pid);  // also from the parent, so Kill9 works even right after Spawn
  std::unique_ptr<ChildProcess> c(new ChildProcess(options));
  c->pid_ = pid;
  return c;
}

ChildProcess::~ChildProcess() {
  if (pid_ > 0 && !exit_) {
    // SIGTERM first: a DDS process that exits cleanly unlinks its shared memory. A
    // SIGKILL leaves its segment and ports in /dev/shm, and later tests on the same
    // host then discover through stale ports (measured: one policy loop test in four
    // lost its episode results with a few hundred of them).
    Terminate();
    if (!Wait(Deadline::InMillis(3000)).has_value()) {
      Kill9();
      Wait(Deadline::InMillis(10000));
    }
  }
}

bool ChildProcess::Running() {
  if (exit_) return false;
  Wait(Deadline::InMillis(0));
  return !exit_;
}

void ChildProcess::Kill9() {
  if (pid_ <= 0 || exit_) return;
  ::kill(-pid_, SIGKILL);
  ::kill(pid_, SIGKILL);
}

void ChildProcess::Terminate() { Signal(SIGTERM); }

void ChildProcess::Signal(int sig) {
  if (pid_ <= 0 || exit_) return;
  ::kill(pid_, sig);
}

std::optional<int> ChildProcess::Wait(Deadline deadline) {
  if (exit_) return exit_;
  for (;;) {
    int status = 0;
    pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) {
      exit_ = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      return exit_;
    }
    if (r < 0 && errno != EINTR) {
      exit_ = -1;  // not our child any more (reaped elsewhere)
      return exit_;
    }
    if (deadline.Expired()) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

std::string ChildProcess::Output() const {
  if (options_.output_path.empty()) return "";
  std::ifstream in(options_.output_path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

bool ChildProcess::WaitForOutput(const std::string& needle, Deadline deadline) {
  for (;;) {
    if (Output().find(needle) != std::string::npos) return true;
    if (!Running()) return Output().find(needle) != std::string::npos;
    if (deadline.Expired()) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

Expected<std::unique_ptr<ChildProcess>> SpawnReady(const ProcessOptions& options,
                                                   const std::string& ready, Deadline deadline) {
  WLA3_ASSIGN_OR_RETURN(std::unique_ptr<ChildProcess> child, ChildProcess::Spawn(options));
  if (!child->WaitForOutput(ready, deadline))
    return Status::Timeout(options.program + " did not print '" + ready + "':\n" + child->Output());
  return child;
}

Expected<RunResult> RunProcess(ProcessOptions options, Deadline deadline) {
  TempDir dir("wla3-run");
  bool own_output = options.output_path.empty();
  if (own_output) options.output_path = dir.File("output");
  int64_t t0 = MonotonicNanos();
  WLA3_ASSIGN_OR_RETURN(auto child, ChildProcess::Spawn(options));
  RunResult r;
  std::optional<int> rc = child->Wait(deadline);
  if (!rc) {
    child->Kill9();
    child->Wait(Deadline::InMillis(10000));
    r.exit_code = 124;
  } else {
    r.exit_code = *rc;
  }
  r.seconds = double(MonotonicNanos() - t0) / 1e9;
  r.output = child->Output();
  return r;
}

}  // namespace wla3::testing
