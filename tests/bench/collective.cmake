# Collective benchmarks (tests/bench/collective/run.sh): our allreduce over Fast DDS and
# OpenMPI's MPI_Allreduce side by side. MPI is a yardstick only: without it the MPI
# program is not built and run.sh says so.
if(WLA3_BUILD_BENCH)
  wla3_executable(wla3_bench_allreduce
    SOURCES ${CMAKE_CURRENT_LIST_DIR}/collective/bench_allreduce.cc
    LIBS wla3_collective)
  find_package(MPI QUIET COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    add_executable(wla3_bench_mpi_allreduce ${CMAKE_CURRENT_LIST_DIR}/collective/mpi_allreduce_bench.cc)
    target_link_libraries(wla3_bench_mpi_allreduce PRIVATE MPI::MPI_CXX)
    wla3_apply_flags(wla3_bench_mpi_allreduce)
  else()
    message(STATUS "MPI not found: wla3_bench_mpi_allreduce (the OpenMPI yardstick) is not built")
  endif()
endif()
