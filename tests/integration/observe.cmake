# What a user watches, from real processes: the coordinator's /metrics and JSON API while
# a job runs, its dashboard in headless Chromium (a screenshot lands in
# build/test-artifacts/dashboard.png), an eval job's rollout videos played there, and the
# policy service's /metrics. Pages are parsed
# by Debian's python3-prometheus-client.
if(NOT TARGET wla3_test_support)
  add_subdirectory(${CMAKE_SOURCE_DIR}/tests/support ${CMAKE_BINARY_DIR}/tests/support)
endif()
if(TARGET wla3-coordinator AND TARGET wla3-worker AND TARGET wla3-policy AND TARGET wla3-g1sim)
  wla3_unit_test(wla3_observe_integration_test
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/observe/observe_test.cc
    LIBS wla3_test_support wla3_dds wla3_idl_robot wla3_idl_policy PkgConfig::CPPHTTPLIB
         nlohmann_json::nlohmann_json
    LABELS integration TIMEOUT 240)
  target_include_directories(wla3_observe_integration_test PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/policy)
  add_dependencies(wla3_observe_integration_test wla3 wla3-coordinator wla3-worker wla3-policy
    wla3-g1sim)
endif()
