# Policy service: wla3-policy and wla3-g1sim run in separate processes over DDS (two
# robots served by key, chunks executed, episode results, status and timing), and a
# ROS 2-style reader that registers only the ActionChunk_ type name.
# tests/CMakeLists.txt does not list tests/support in this tree; add it once here so that
# the test-support library exists whoever includes it first.
if(NOT TARGET wla3_test_support)
  add_subdirectory(${CMAKE_SOURCE_DIR}/tests/support ${CMAKE_BINARY_DIR}/tests/support)
endif()
if(TARGET wla3-policy AND TARGET wla3-g1sim)
  wla3_unit_test(wla3_policy_integration_test
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/policy/policy_loop_test.cc
    LIBS wla3_policy_service wla3_dds wla3_idl_robot wla3_idl_policy wla3_test_support
    LABELS integration TIMEOUT 150)
  target_include_directories(wla3_policy_integration_test PRIVATE ${CMAKE_CURRENT_LIST_DIR}/policy)
  add_dependencies(wla3_policy_integration_test wla3-policy wla3-g1sim)
endif()
# An untrained gpm_post checkpoint of a chosen preset (make_gpm_checkpoint.cc), for the
# GPM closed-loop test and the latency benchmark.
if(TARGET wla3_models)
  wla3_executable(wla3_make_gpm_checkpoint
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/policy/make_gpm_checkpoint.cc
    LIBS wla3_models wla3_nn CLI11::CLI11)
  if(TARGET wla3_policy_integration_test)
    add_dependencies(wla3_policy_integration_test wla3_make_gpm_checkpoint)
  endif()
  # A lockstep run of the simulated robot against a learned policy repeats exactly under
  # another load (the script lives with the other g1sim loop tests).
  if(TARGET wla3-policy AND TARGET wla3-g1sim)
    add_test(NAME g1sim_lockstep_repeats
      COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/lockstep_test.sh)
    set_tests_properties(g1sim_lockstep_repeats PROPERTIES
      LABELS integration TIMEOUT 240
      ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}")
  endif()
endif()
# The robot executes chunks only from the policy service it trusts, by service id and,
# under the secure profile, by authenticated identity (make-pki needs the CLI).
if(TARGET wla3-policy AND TARGET wla3-g1sim AND TARGET wla3)
  add_test(NAME g1sim_trusted_service
    COMMAND ${CMAKE_CURRENT_LIST_DIR}/g1sim/trust_test.sh)
  set_tests_properties(g1sim_trusted_service PROPERTIES
    LABELS integration TIMEOUT 240
    ENVIRONMENT "WLA3_BIN_DIR=${CMAKE_BINARY_DIR}/bin;WLA3_REPO_DIR=${WLA3_REPO_DIR}")
endif()
# The eval stage in-process: aggregation, report files, and one rank's real run of
# wla3-policy (zero-compute) and wla3-g1sim over a private domain.
if(TARGET wla3_stages AND TARGET wla3-policy AND TARGET wla3-g1sim)
  wla3_unit_test(wla3_eval_stage_test
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/policy/eval_stage_test.cc
    LIBS wla3_stages wla3_test_support nlohmann_json::nlohmann_json
    LABELS integration TIMEOUT 150)
  add_dependencies(wla3_eval_stage_test wla3-policy wla3-g1sim)
  if(TARGET wla3_make_gpm_checkpoint)
    add_dependencies(wla3_eval_stage_test wla3_make_gpm_checkpoint)
  endif()
endif()
# `wla3 topic list|echo|hz` against a real wla3-policy and wla3-g1sim robot.
if(TARGET wla3 AND TARGET wla3-policy AND TARGET wla3-g1sim)
  wla3_unit_test(wla3_topic_command_test
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/policy/topic_command_test.cc
    LIBS wla3_test_support nlohmann_json::nlohmann_json
    LABELS integration TIMEOUT 150)
  add_dependencies(wla3_topic_command_test wla3 wla3-policy wla3-g1sim)
endif()
