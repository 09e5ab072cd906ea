// Child processes: a program run as a child in its own process group, with stdout and
// stderr going to a log file. A Child is killed (the whole group, SIGKILL) and reaped by
// its destructor whatever happened, and dies with its parent (PR_SET_PDEATHSIG), so no
// caller leaves a process behind. Poll() never blocks; callers bound their waits
// themselves (WaitFor).
#pragma once

#include <sys/types.h>

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "wla3/common/clock.h"
#include "wla3/common/status.h"

namespace wla3 {

class Child {
 public:
  // Starts `program` with `args`, output appended to `log`. Errors: IoError when the
  // log cannot be opened or fork fails (an exec failure shows as exit status 127).
  static Expected<std::unique_ptr<Child>> Spawn(const std::string& program,
                                                const std::vector<std::string>& args,
                                                const std::string& log);
  ~Child();
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  // The exit status (128 + signal when killed), or nullopt while running.
  std::optional<int> Poll();
  // Asks the child to stop (SIGTERM); the destructor still kills what remains.
  void Terminate();
  // Everything the child wrote so far, and its last `n` characters.
  std::string Output() const;
  std::string Tail(size_t n = 1500) const;

 private:
  Child() = default;
  pid_t pid_ = -1;
  std::optional<int> exit_;
  std::string log_;
};

// Polls `child` until it exits or `deadline` passes: its exit status, or nullopt at the
// deadline (the child is left running; its destructor kills it).
std::optional<int> WaitFor(Child& child, Deadline deadline);

// Runs `program` with `args` to its end, output to `log`, bounded by `timeout_ms`: Ok
// when it exits 0 (the log is then removed); else Internal naming the exit status, or
// the timeout, and the output's tail. Errors of Spawn pass through.
Status RunToCompletion(const std::string& program, const std::vector<std::string>& args,
                       const std::string& log, int64_t timeout_ms);

// The path of `name` on $PATH (an executable regular file), or "" when none is.
std::string FindOnPath(const std::string& name);

}  // namespace wla3
