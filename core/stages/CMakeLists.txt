# wla3_stages: the Stage interface, the registry of stage implementations and the
# stages themselves, one src/<stage>.cc each (picked up by the glob).
file(GLOB wla3_stages_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cc)
wla3_library(wla3_stages
  SOURCES ${wla3_stages_sources}
  PUBLIC_LIBS wla3_jobs
  PRIVATE_LIBS Eigen3::Eigen OpenMP::OpenMP_CXX nlohmann_json::nlohmann_json)
# Training stages build on the model, optimiser and collective libraries (DESIGN.md §2:
# tensor <- nn <- models <- stages; dds <- collective <- stages). Only the worker links
# wla3_stages; the coordinator never does.
foreach(lib wla3_catalogue wla3_tensor wla3_nn wla3_models wla3_data wla3_collective wla3_dds)
  if(TARGET ${lib})
    target_link_libraries(wla3_stages PUBLIC ${lib})
  endif()
endforeach()
# GCC 12 reports its own AVX-512 intrinsics (_mm512_undefined_ps, used by Eigen's GEMM
# kernels) as maybe-uninitialised; the warning is about the compiler's header, not ours.
target_compile_options(wla3_stages PRIVATE -Wno-maybe-uninitialized)
