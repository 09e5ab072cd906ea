// A DDS domain no other test process uses at the same time (ctest runs tests in
// parallel, each in its own process).
#pragma once

#include <unistd.h>

namespace wla3::dds::testing {
inline int UniqueDomain() { return 100 + static_cast<int>(getpid() % 120); }
}  // namespace wla3::dds::testing
