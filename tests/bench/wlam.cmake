# WLAM stages run in-process, one rank per process (tests/bench/wlam/run.sh): the
# benchmark of WLAM training samples/s with 1 and 2 workers, and the results of
# docs/results.md.
if(WLA3_BUILD_BENCH)
  wla3_executable(wla3_wlam_run
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/wlam/wlam_run.cc
    LIBS wla3_stages wla3_jobs wla3_dds)
endif()
