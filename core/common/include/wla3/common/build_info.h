// What this binary was built with; printed by every process's --version.
#pragma once

#include <string>

namespace wla3 {

// e.g. "wla3 0.1.0 (RelWithDebInfo, g++ 12.2.0, -march=native: on, sanitizers: none)"
std::string VersionString(const char* program);
bool BuiltWithNativeArch();

}  // namespace wla3
