# wla3_coordinator_lib: job store (SQLite), worker registry, scheduler, and its read-only
# HTTP face (dashboard, JSON API, /metrics). Links no tensor, nn or model code: the
# coordinator schedules, it does not train (DESIGN.md §2).

# The dashboard is one HTML file, compiled in so that the binary serves it alone.
file(READ ${CMAKE_CURRENT_SOURCE_DIR}/src/dashboard.html WLA3_DASHBOARD_HTML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS src/dashboard.html)
configure_file(src/dashboard_page.cc.in ${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cc @ONLY)

wla3_library(wla3_coordinator_lib
  SOURCES src/job_store.cc src/job_store_log.cc src/worker_registry.cc src/scheduler.cc src/worker_reports.cc
          src/scheduler_views.cc
          src/control_service.cc src/http_api.cc
          src/artifact_files.cc
          ${CMAKE_CURRENT_BINARY_DIR}/dashboard_page.cc
  PUBLIC_LIBS wla3_jobs wla3_http
  PRIVATE_LIBS SQLite::SQLite3 nlohmann_json::nlohmann_json)

if(TARGET wla3_jobs_dds)
  wla3_executable(wla3-coordinator
    SOURCES src/main.cc
    LIBS wla3_coordinator_lib wla3_jobs_dds CLI11::CLI11)
endif()
