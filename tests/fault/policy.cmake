# Policy-service faults: bad observations over DDS (error status per robot, others
# served), unusable checkpoints refused at start-up (missing, corrupt, another kind).
if(TARGET wla3-policy)
  wla3_unit_test(wla3_policy_fault_test
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/policy/policy_fault_test.cc
    LIBS wla3_policy_service wla3_dds wla3_idl_robot wla3_idl_policy wla3_test_support
    LABELS fault TIMEOUT 120)
  target_include_directories(wla3_policy_fault_test PRIVATE
    ${CMAKE_CURRENT_LIST_DIR}/../integration/policy)
  if(TARGET wla3_models)
    target_link_libraries(wla3_policy_fault_test PRIVATE wla3_models wla3_nn)
  endif()
  add_dependencies(wla3_policy_fault_test wla3-policy)
endif()
# A robot client killed (kill -9) mid-episode: the other robot is served without a stall
# and the killed robot's slot goes to a new robot once it has been silent.
if(TARGET wla3-policy AND TARGET wla3-g1sim)
  add_test(NAME policy_fault_client_kill
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/policy/client_kill_test.sh)
  set_tests_properties(policy_fault_client_kill PROPERTIES
    LABELS fault TIMEOUT 180
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}")
endif()
