# wla3_test_support: child processes that are always reaped, unique DDS domains, temp
# folders, binary paths (include "wla3/testing/support.h"), headless Chromium
# ("wla3/testing/browser.h"); netns.sh for multi-host tests.
wla3_library(wla3_test_support
  SOURCES src/support.cc src/process_cluster.cc src/browser.cc
  PUBLIC_LIBS wla3_common
  PRIVATE_LIBS nlohmann_json::nlohmann_json)

# wla3_test_cluster: coordinator + workers + client in one process over the in-process
# transport ("wla3/testing/in_process_cluster.h").
wla3_library(wla3_test_cluster
  SOURCES src/in_process_cluster.cc
  PUBLIC_LIBS wla3_coordinator_lib wla3_worker_lib wla3_test_support
  PRIVATE_LIBS nlohmann_json::nlohmann_json)

# wla3_test_history: the history checker of the fault tests ("wla3/testing/history_checker.h").
wla3_library(wla3_test_history
  SOURCES src/history_checker.cc
  PUBLIC_LIBS wla3_coordinator_lib wla3_common
  PRIVATE_LIBS nlohmann_json::nlohmann_json)

wla3_unit_test(wla3_history_checker_test
  SOURCES history_checker_test.cc
  LIBS wla3_test_history wla3_test_cluster)
