# wla3_stages: the Stage interface, the registry of stage implementations and the
# stages themselves, one src/<stage>.cc each (picked up by the glob).
file(GLOB wla3_stages_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
wla3_library(wla3_stages
  SOURCES ${wla3_stages_sources}
  PUBLIC_LIBS wla3_jobs
  PRIVATE_LIBS Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
# GCC 12 reports its own AVX-512 intrinsics (_mm512_undefined_ps, used by Eigen's GEMM
# kernels) as maybe-uninitialised; the warning is about the compiler's header, not ours.
target_compile_options(wla3_stages PRIVATE -Wno-maybe-uninitialized)
