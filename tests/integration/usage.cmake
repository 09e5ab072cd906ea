# Command lines: every binary's usage errors (exit code, message) and --help examples; the
# experiment scripts' job specs, validated without a cluster.
if(TARGET wla3-coordinator AND TARGET wla3-worker AND TARGET wla3-policy AND TARGET wla3-g1sim
   AND TARGET wla3)
  add_test(NAME usage_errors COMMAND ${CMAKE_CURRENT_LIST_DIR}/usage/usage_errors_test.sh)
  set_tests_properties(usage_errors PROPERTIES LABELS integration TIMEOUT 60
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin")
  add_test(NAME experiment_specs COMMAND ${CMAKE_CURRENT_LIST_DIR}/usage/experiment_specs_test.sh)
  set_tests_properties(experiment_specs PROPERTIES LABELS integration TIMEOUT 120
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}")
endif()
