#include <cstdlib>

#include "child_process.h"
#include "wla3/common/file.h"

namespace wla3::stages {

std::string BinDir() {
  if (const char* env = std::getenv("WLA3_BIN_DIR"); env != nullptr && *env) return env;
  const std::string dir = ExecutableDir();
  return dir.empty() ? std::string(".") : dir;
}

}  // namespace wla3::stages
