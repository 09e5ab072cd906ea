// What /proc says of a process, for tests and the soak that bound a process's memory.
// Header-only.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <fstream>
#include <limits>
#include <string>

namespace wla3::testing {

// VmRSS of process `pid`, KiB; -1 when it cannot be read (the process is gone).
inline int64_t RssKiB(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      int64_t kib = -1;
      in >> kib;
      return kib;
    }
    in.ignore(std::numeric_limits<std::streamsize>::max(), '\n');
  }
  return -1;
}

}  // namespace wla3::testing
