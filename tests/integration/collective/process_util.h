// Helpers for multi-process tests: spawn wla3 binaries with their output in files, wait
// with a bound, and always kill what is left (RAII).
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

extern char** environ;

namespace wla3::testing {

// WLA3_BIN_DIR, else <folder of this test binary>/../bin (tests live in <build>/tests).
inline std::string BinDir() {
  const char* d = std::getenv("WLA3_BIN_DIR");
  if (d != nullptr && *d != '\0') return d;
  char self[4096] = {};
  const ssize_t n = readlink("/proc/self/exe", self, sizeof(self) - 1);
  std::string exe =
      n > 0 ? std::string(self, static_cast<size_t>(n)) : std::string("build/tests/x");
  return exe.substr(0, exe.rfind('/')) + "/../bin";
}

inline std::string ReadAll(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline std::vector<float> ReadFloats(const std::string& path) {
  const std::string s = ReadAll(path);
  std::vector<float> v(s.size() / sizeof(float));
  std::memcpy(v.data(), s.data(), v.size() * sizeof(float));
  return v;
}

// key=value fields of every line of `text` that starts with `prefix`.
inline std::vector<std::map<std::string, std::string>> Lines(const std::string& text,
                                                             const std::string& prefix) {
  std::vector<std::map<std::string, std::string>> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind(prefix, 0) != 0) continue;
    std::map<std::string, std::string> kv;
    std::istringstream words(line);
    std::string w;
    while (words >> w) {
      const size_t eq = w.find('=');
      if (eq != std::string::npos) kv[w.substr(0, eq)] = w.substr(eq + 1);
    }
    out.push_back(std::move(kv));
  }
  return out;
}

class Processes {
 public:
  ~Processes() { KillAll(); }

  // Starts `argv` (argv[0] a path) with stdout and stderr appended to `log`; an optional
  // prefix command (e.g. {"ip", "netns", "exec", "ns1"}) runs it elsewhere.
  pid_t Start(const std::vector<std::string>& argv, const std::string& log) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    pid_t pid = -1;
    if (posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ) != 0) pid = -1;
    posix_spawn_file_actions_destroy(&fa);
    if (pid > 0) pids_.push_back(pid);
    return pid;
  }

  // Exit status of `pid`, or -1 if it did not end within `timeout` (it is then killed).
  int Wait(pid_t pid, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (true) {
      int status = 0;
      pid_t r = waitpid(pid, &status, WNOHANG);
      if (r == pid) {
        Forget(pid);
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      if (std::chrono::steady_clock::now() > end) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        Forget(pid);
        return -1;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  void Kill9(pid_t pid) { kill(pid, SIGKILL); }

  void KillAll() {
    for (pid_t p : pids_) {
      kill(p, SIGKILL);
      int status;
      waitpid(p, &status, 0);
    }
    pids_.clear();
  }

 private:
  void Forget(pid_t pid) {
    for (size_t i = 0; i < pids_.size(); ++i) {
      if (pids_[i] == pid) {
        pids_.erase(pids_.begin() + static_cast<long>(i));
        return;
      }
    }
  }
  std::vector<pid_t> pids_;
};

// A DDS domain for one test, distinct per test name and per ctest process.
inline int TestDomain(const std::string& name) {
  uint64_t h = 1469598103934665603ull;
  for (char c : name) h = (h ^ static_cast<uint8_t>(c)) * 1099511628211ull;
  return 20 + static_cast<int>((h ^ static_cast<uint64_t>(getpid())) % 200);
}

inline std::string TempDir(const std::string& name) {
  std::string d = "/tmp/wla3-test-" + name + "-" + std::to_string(getpid());
  std::string cmd = "mkdir -p " + d;
  if (std::system(cmd.c_str()) != 0) return "/tmp";
  return d;
}

}  // namespace wla3::testing
