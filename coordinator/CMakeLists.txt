# wla3_coordinator_lib: job store (SQLite), worker registry, scheduler. Links no tensor,
# nn or model code: the coordinator schedules, it does not train (DESIGN.md §2).
wla3_library(wla3_coordinator_lib
  SOURCES src/job_store.cc src/membership.cc src/scheduler.cc
  PUBLIC_LIBS wla3_jobs
  PRIVATE_LIBS SQLite::SQLite3 nlohmann_json::nlohmann_json)

if(TARGET wla3_jobs_dds)
  wla3_executable(wla3-coordinator
    SOURCES src/main.cc
    LIBS wla3_coordinator_lib wla3_jobs_dds CLI11::CLI11)
endif()
