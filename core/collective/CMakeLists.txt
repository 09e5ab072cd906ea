# wla3_collective: allreduce, reduce and broadcast of flat float buffers, membership
# generations, and their transports (in-process for tests, Fast DDS between processes).
wla3_library(wla3_collective
  SOURCES
    src/communicator.cc src/internal.cc
    src/allreduce.cc src/reduce.cc src/broadcast.cc
    src/membership.cc
    transport/inproc/inproc_transport.cc
    transport/dds/dds_transport.cc
    transport/shm/shm_transport.cc
  PUBLIC_LIBS wla3_common
  PRIVATE_LIBS wla3_idl_collective fastrtps fastcdr rt)

# core/stages compiles the shared training loop and the regress stage (src/training_loop.cc,
# src/regress_stage.cc), which need the collective, the parameter arena and DDS settings.
# Its own CMakeLists names only wla3_jobs, so the link is added here, once every folder
# is known (end of the top-level directory).
if(EXISTS ${CMAKE_SOURCE_DIR}/core/stages/src/training_loop.cc)
  cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR}
    CALL target_link_libraries wla3_stages PUBLIC wla3_collective wla3_nn wla3_dds)
endif()
