# Command lines: every binary's usage errors (exit code, message) and --help examples.
if(TARGET wla3-coordinator AND TARGET wla3-worker AND TARGET wla3-policy AND TARGET wla3-g1sim
   AND TARGET wla3)
  add_test(NAME usage_errors COMMAND ${CMAKE_CURRENT_LIST_DIR}/usage/usage_errors_test.sh)
  set_tests_properties(usage_errors PROPERTIES LABELS integration TIMEOUT 60
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
endif()
