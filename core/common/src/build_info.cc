#include "wla3/common/build_info.h"

namespace wla3 {

bool BuiltWithNativeArch() { return WLA3_BUILD_NATIVE != 0; }

std::string VersionString(const char* program) {
  std::string s = std::string(program) + " " + WLA3_VERSION + " (" + WLA3_BUILD_TYPE + ", g++ " +
                  __VERSION__ + ", -march=native: " + (BuiltWithNativeArch() ? "on" : "off") +
                  ", sanitizers: " + (WLA3_BUILD_SANITIZE[0] ? WLA3_BUILD_SANITIZE : "none") + ")";
  return s;
}

}  // namespace wla3
