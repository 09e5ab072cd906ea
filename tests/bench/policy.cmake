# The policy benchmark (tests/bench/run policy, tests/bench/policy/run.sh): observation ->
# chunk round trip against wla3-policy for the GPM at tiny and small with 10 flow steps,
# and the same loop with the zero-compute policy for the DDS transport overhead.
if(WLA3_BUILD_BENCH AND TARGET wla3-policy)
  wla3_executable(wla3_bench_policy
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/policy/bench_policy.cc
    LIBS wla3_dds wla3_idl_robot wla3_idl_policy CLI11::CLI11)
endif()
