# g1sim: malformed, non-finite, out-of-limit, stale and late action chunks from a broken
# policy never crash `wla3-g1sim run`; they are rejected and counted, and a policy whose
# every answer is late (or no policy at all) ends the run with a clear error.
if(TARGET wla3-g1sim)
  add_executable(g1sim_bad_policy ${CMAKE_CURRENT_LIST_DIR}/g1sim/bad_policy.cc)
  set_target_properties(g1sim_bad_policy PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_link_libraries(g1sim_bad_policy PRIVATE wla3_dds wla3_idl_robot CLI11::CLI11)
  wla3_apply_flags(g1sim_bad_policy)
  add_test(NAME g1sim_fault_chunks
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/bad_chunks_test.sh)
  set_tests_properties(g1sim_fault_chunks PROPERTIES
    LABELS fault TIMEOUT 180
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_TEST_BIN_DIR=${CMAKE_BINARY_DIR}/tests;WLA3_REPO_DIR=${WLA3_REPO_DIR}")
  # The policy killed (kill -9) mid-episode and another started: the robot holds still,
  # resumes within a bound and ends in the state of an uninterrupted episode.
  add_test(NAME g1sim_fault_policy_kill
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/policy_kill_test.sh)
  set_tests_properties(g1sim_fault_policy_kill PROPERTIES
    LABELS fault TIMEOUT 180
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}")
  # The robot's wall clock steps 30 s at a time during an episode (libfaketime; skipped
  # without it): no chunk is aged or freshened by it.
  add_test(NAME g1sim_fault_clock_step
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/clock_step_test.sh)
  set_tests_properties(g1sim_fault_clock_step PROPERTIES
    LABELS fault TIMEOUT 180 SKIP_RETURN_CODE 77
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}")
endif()
