// The DDS domain of this test process: taken once from the host-wide lock-file
// allocator (wla3/testing/support.h), so that no concurrent test process or eval stage
// shares it; every participant of the process uses it, so that they find each other.
#pragma once

#include "wla3/testing/support.h"

namespace wla3::dds::testing {
inline int UniqueDomain() {
  static const int domain = wla3::testing::UniqueDomain();
  return domain;
}
}  // namespace wla3::dds::testing
