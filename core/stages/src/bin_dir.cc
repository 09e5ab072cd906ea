#include <cstdlib>
#include <filesystem>

#include "child_process.h"

namespace wla3::stages {

std::string BinDir() {
  if (const char* env = std::getenv("WLA3_BIN_DIR"); env != nullptr && *env) return env;
  std::error_code ec;
  const auto exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : exe.parent_path().string();
}

}  // namespace wla3::stages
