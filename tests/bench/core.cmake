# The core benchmark (tests/bench/run core): our training step and the GEMM roof.
if(WLA3_BUILD_BENCH)
  wla3_executable(wla3_bench_core
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/core/bench_core.cc
    LIBS wla3_nn wla3_tensor)
  target_compile_options(wla3_bench_core PRIVATE -O3)
endif()
