// What the fuzz targets that read files share: where an input is written for the reader
// under test, and where tests/fuzz/run wants the seeds.
//
//   const std::string& path = fuzz::WriteInput("episode", data, size);  // then read it
//   if (const char* dir = fuzz::SeedDir()) { ... write valid samples into dir ... }
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <string>

namespace wla3::fuzz {

// Writes the input to one file per target and process on tmpfs and returns its path; the
// file is removed when the process exits. A real file, not a memfd: HDF5 refuses a
// memfd's /proc/self/fd path as a corrupt file.
inline const std::string& WriteInput(const char* target, const uint8_t* data, size_t size) {
  static const std::string path = [target] {
    std::string p = "/dev/shm/wla3-fuzz-" + std::string(target) + "-" + std::to_string(getpid());
    static std::string removed_at_exit;
    removed_at_exit = p;
    std::atexit([] { std::remove(removed_at_exit.c_str()); });
    return p;
  }();
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!f) __builtin_trap();
  return path;
}

// The folder tests/fuzz/run names in WLA3_FUZZ_SEEDS for the target's own seeds, or null.
inline const char* SeedDir() { return std::getenv("WLA3_FUZZ_SEEDS"); }

}  // namespace wla3::fuzz
