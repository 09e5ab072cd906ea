# wla3_test_support: child processes that are always reaped, unique DDS domains, temp
# folders, binary paths (include "wla3/testing/support.h"); netns.sh for multi-host tests.
wla3_library(wla3_test_support
  SOURCES src/support.cc
  PUBLIC_LIBS wla3_common)
