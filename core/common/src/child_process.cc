#include "wla3/common/child_process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

namespace wla3 {

Expected<std::unique_ptr<Child>> Child::Spawn(const std::string& program,
                                              const std::vector<std::string>& args,
                                              const std::string& log) {
  std::unique_ptr<Child> c(new Child);
  c->log_ = log;
  std::vector<std::string> argv_s = {program};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
  if (fd < 0) return Status::IoError("cannot open " + log + " for the output of " + program);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fd);
    return Status::IoError("fork failed starting " + program);
  }
  if (pid == 0) {
    ::setpgid(0, 0);
    ::prctl(PR_SET_PDEATHSIG, SIGKILL);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(fd, 1);
    ::dup2(fd, 2);
    ::execv(program.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(fd);
  ::setpgid(pid, pid);
  c->pid_ = pid;
  return c;
}

Child::~Child() {
  if (pid_ > 0 && !exit_) {
    ::kill(-pid_, SIGKILL);
    ::kill(pid_, SIGKILL);
    int st = 0;
    ::waitpid(pid_, &st, 0);
  }
}

std::optional<int> Child::Poll() {
  if (exit_) return exit_;
  int st = 0;
  if (::waitpid(pid_, &st, WNOHANG) == pid_)
    exit_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
  return exit_;
}

void Child::Terminate() {
  if (!exit_) ::kill(pid_, SIGTERM);
}

std::string Child::Output() const {
  std::ifstream f(log_);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string Child::Tail(size_t n) const {
  const std::string o = Output();
  return o.size() > n ? o.substr(o.size() - n) : o;
}

std::optional<int> WaitFor(Child& child, Deadline deadline) {
  for (;;) {
    if (std::optional<int> rc = child.Poll()) return rc;
    if (deadline.Expired()) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

Status RunToCompletion(const std::string& program, const std::vector<std::string>& args,
                       const std::string& log, int64_t timeout_ms) {
  WLA3_ASSIGN_OR_RETURN(std::unique_ptr<Child> child, Child::Spawn(program, args, log));
  const std::optional<int> rc = WaitFor(*child, Deadline::InMillis(timeout_ms));
  if (rc != 0)
    return Status::Internal(
        program + " " +
        (rc ? "exited " + std::to_string(*rc) : "ran past " + std::to_string(timeout_ms) + " ms") +
        ": " + child->Tail(600));
  std::error_code ec;
  std::filesystem::remove(log, ec);
  return Status::Ok();
}

std::string FindOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    const std::string p = dir + "/" + name;
    std::error_code ec;
    if (std::filesystem::is_regular_file(p, ec) && ::access(p.c_str(), X_OK) == 0) return p;
  }
  return "";
}

}  // namespace wla3
