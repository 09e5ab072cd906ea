# g1sim: the simulator's command line end to end, and the expert success script on a
# few episodes per task (the 50-episode figures in docs/simulator.md come from the
# same script).
if(TARGET wla3-g1sim)
  add_test(NAME g1sim_cli
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/cli_test.sh)
  add_test(NAME g1sim_expert_success
    COMMAND ${WLA3_REPO_DIR}/clients/g1sim/scripts/expert_success.sh --episodes 2 --jobs 2)
  # Closed loop over DDS: run against expert-serve in separate processes, every task
  # (the figures in docs/simulator.md come from the same script with more episodes),
  # and two robots served at once by key.
  add_test(NAME g1sim_closed_loop_success
    COMMAND ${WLA3_REPO_DIR}/clients/g1sim/scripts/closed_loop_success.sh --episodes 1 --min-rate 100)
  add_test(NAME g1sim_closed_loop_two_robots
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/closed_loop_test.sh)
  # Recorded episodes of every task replayed in process through the loop's chunk path.
  add_test(NAME g1sim_replay
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/replay_test.sh)
  # Expert takeovers of a policy's episodes (DAgger data), against real policy processes.
  add_test(NAME g1sim_takeover
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/takeover_test.sh)
  # The robot and the expert on different hosts (network namespaces) over the lan
  # profile; skipped where namespaces are not permitted.
  add_test(NAME g1sim_lan
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/lan_test.sh)
  set_tests_properties(g1sim_lan PROPERTIES SKIP_RETURN_CODE 77)
  set_tests_properties(g1sim_cli g1sim_expert_success g1sim_closed_loop_success g1sim_lan
    g1sim_closed_loop_two_robots g1sim_replay g1sim_takeover PROPERTIES
    LABELS integration TIMEOUT 240
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}")
endif()
