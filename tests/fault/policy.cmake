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
