# The g1sim benchmark (tests/bench/run g1sim, tests/bench/g1sim/run.sh): steps/s with
# three cameras on one core (wla3_bench_g1sim) and parallel recording (wla3-g1sim record).
if(WLA3_BUILD_BENCH AND TARGET wla3_g1sim)
  wla3_executable(wla3_bench_g1sim
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/g1sim/bench_g1sim.cc
    LIBS wla3_g1sim)
endif()
