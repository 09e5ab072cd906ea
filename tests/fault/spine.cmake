# Control-plane fault tests: kill -9 of coordinator and workers, SIGTERM drains, a
# coordinator in a crash loop, and a multi-host run in network namespaces (skipped where
# namespaces are not permitted). Serial: the crash loop's training job takes both cores
# for a minute, and beside it other tests missed their latency bounds.
wla3_unit_test(wla3_spine_fault_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/spine/spine_fault_test.cc
  LIBS wla3_test_support wla3_test_history nlohmann_json::nlohmann_json
  LABELS fault
  TIMEOUT 300
  SERIAL)
add_dependencies(wla3_spine_fault_test wla3 wla3-coordinator wla3-worker)

# The coordinator's database, and a checkpoint, on a 1 MiB tmpfs that fills up (skipped
# where mounting in a private namespace is not permitted).
wla3_unit_test(wla3_full_disk_fault_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/spine/full_disk_test.cc
  LIBS wla3_test_cluster wla3_test_history wla3_nn nlohmann_json::nlohmann_json
  LABELS fault
  TIMEOUT 120)

# Wall-clock skew between hosts and steps of the coordinator's wall clock, with
# libfaketime preloaded into chosen processes (skipped without it). Serial: the adoption
# test stops and kills workers on timing bounds.
wla3_unit_test(wla3_clock_fault_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/spine/clock_fault_test.cc
  LIBS wla3_test_support wla3_test_history nlohmann_json::nlohmann_json
  LABELS fault
  TIMEOUT 300
  SERIAL)
add_dependencies(wla3_clock_fault_test wla3 wla3-coordinator wla3-worker)

# One client flooding the coordinator's request topic from a process of its own
# (wla3_control_flooder) while another client's calls are timed. Serial: the flooder takes
# a core as long as it runs.
wla3_executable(wla3_control_flooder
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/spine/control_flooder.cc
  LIBS wla3_dds wla3_idl_control wla3_control_topics)
wla3_unit_test(wla3_control_flood_fault_test
  SOURCES ${CMAKE_CURRENT_LIST_DIR}/spine/control_flood_test.cc
  LIBS wla3_test_support wla3_dds wla3_idl_control wla3_control_topics
  LABELS fault
  TIMEOUT 120
  SERIAL)
add_dependencies(wla3_control_flood_fault_test wla3 wla3-coordinator wla3_control_flooder)
