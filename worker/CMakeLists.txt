# wla3_worker_lib: takes assignments and runs stages; wla3-worker wires it to DDS.
wla3_library(wla3_worker_lib
  SOURCES src/worker.cc
  PUBLIC_LIBS wla3_jobs wla3_stages
  PRIVATE_LIBS nlohmann_json::nlohmann_json)

if(TARGET wla3_jobs_dds)
  wla3_executable(wla3-worker
    SOURCES src/main.cc
    LIBS wla3_worker_lib wla3_jobs_dds CLI11::CLI11)
endif()
