# g1sim: the simulator's command line end to end, and the expert success script on a
# few episodes per task (the 50-episode figures in docs/simulator.md come from the
# same script).
if(TARGET wla3-g1sim)
  add_test(NAME g1sim_cli
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/cli_test.sh)
  add_test(NAME g1sim_expert_success
    COMMAND ${WLA3_REPO_DIR}/clients/g1sim/scripts/expert_success.sh --episodes 2 --jobs 2)
  set_tests_properties(g1sim_cli g1sim_expert_success PROPERTIES
    LABELS integration TIMEOUT 240
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}")
endif()
