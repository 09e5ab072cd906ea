# GPM inference timing per chunk against the number of flow steps (tests/bench/gpm/run.sh,
# docs/benchmarks.md "## gpm"). The training stages run through wla3_wlam_run (wlam.cmake),
# which runs any built-in stage kind in-process.
if(WLA3_BUILD_BENCH)
  wla3_executable(wla3_gpm_infer_bench
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/gpm/infer_bench.cc
    LIBS wla3_models)
endif()
