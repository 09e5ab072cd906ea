# libFuzzer targets (preset `fuzz`: clang-14, ASan + UBSan, every library built with
# fuzzer coverage). tests/fuzz/run builds and runs them; docs/reliability.md has the
# execution counts.
#
#   wla3_fuzz_target(NAME SOURCE LIBS ...)   the binary build-fuzz/fuzz/NAME_fuzz
function(wla3_fuzz_target name)
  cmake_parse_arguments(ARG "" "SOURCE" "LIBS" ${ARGN})
  add_executable(${name}_fuzz ${ARG_SOURCE})
  target_link_libraries(${name}_fuzz PRIVATE ${ARG_LIBS})
  target_link_options(${name}_fuzz PRIVATE -fsanitize=fuzzer)
  set_target_properties(${name}_fuzz PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
  wla3_apply_flags(${name}_fuzz)
  add_dependencies(wla3_fuzz ${name}_fuzz)
endfunction()

add_custom_target(wla3_fuzz)
wla3_fuzz_target(job_spec SOURCE job_spec_fuzz.cc LIBS wla3_jobs)
wla3_fuzz_target(checkpoint SOURCE checkpoint_fuzz.cc LIBS wla3_nn)
wla3_fuzz_target(cdr SOURCE cdr_fuzz.cc
  LIBS wla3_dds wla3_idl_collective wla3_idl_control wla3_idl_policy wla3_idl_robot)
wla3_fuzz_target(episode SOURCE episode_fuzz.cc LIBS wla3_data)
wla3_fuzz_target(annotation SOURCE annotation_fuzz.cc LIBS wla3_data)
wla3_fuzz_target(control_handlers SOURCE control_handlers_fuzz.cc
  LIBS wla3_coordinator_lib wla3_jobs_dds wla3_idl_control)
wla3_fuzz_target(collective_receive SOURCE collective_receive_fuzz.cc LIBS wla3_collective)
wla3_fuzz_target(robot_messages SOURCE robot_messages_fuzz.cc
  LIBS wla3_g1sim_loop wla3_policy_service wla3_catalogue wla3_dds wla3_idl_robot)
