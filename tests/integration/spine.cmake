# Control-plane integration tests: real coordinator, worker and CLI processes over DDS,
# each test on its own DDS domain (so ctest -j may run them side by side).
wla3_unit_test(wla3_spine_integration_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/spine/spine_integration_test.cc
  LIBS wla3_test_support wla3_jobs_dds nlohmann_json::nlohmann_json
  LABELS integration
  TIMEOUT 300)
add_dependencies(wla3_spine_integration_test wla3 wla3-coordinator wla3-worker)
