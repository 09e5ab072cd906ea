# wla3_common: Status/Expected, CHECK, logging, clocks, hashing, build info, child
# processes, whole-file reads and atomic writes, host-wide DDS domain claims.
wla3_library(wla3_common
  SOURCES src/status.cc src/log.cc src/clock.cc src/hash.cc src/build_info.cc
          src/child_process.cc src/histogram.cc src/file.cc src/domain_lock.cc
  PUBLIC_LIBS Threads::Threads)
# The sanitizer list joined with commas: a ';' would split the definition in two.
string(REPLACE ";" "," wla3_sanitize_joined "${WLA3_SANITIZE}")
target_compile_definitions(wla3_common PRIVATE
  WLA3_VERSION="${PROJECT_VERSION}"
  WLA3_BUILD_TYPE="${CMAKE_BUILD_TYPE}"
  WLA3_BUILD_NATIVE=$<BOOL:${WLA3_NATIVE}>
  WLA3_BUILD_SANITIZE="${wla3_sanitize_joined}")
