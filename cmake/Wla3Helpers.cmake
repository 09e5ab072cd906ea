# Build helpers shared by every folder.
#
#   wla3_apply_flags(TARGET)          warnings, -march, sanitizers for wla3's own code
#   wla3_library(NAME SOURCES ... [PUBLIC_LIBS ...] [PRIVATE_LIBS ...])
#       a static library whose public headers live in <folder>/include
#   wla3_executable(NAME SOURCES ... [LIBS ...])   a binary under build/bin
#   wla3_unit_test(NAME SOURCES ... [LIBS ...] [LABELS ...] [TIMEOUT s] [SERIAL])
#       a GoogleTest binary, every TEST registered with ctest (SERIAL: run alone)

set(WLA3_REPO_DIR ${CMAKE_SOURCE_DIR} CACHE INTERNAL "")

function(wla3_apply_flags target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  if(WLA3_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# Flags that must be identical for every translation unit (ABI- and Eigen-relevant),
# so they are set globally rather than per target.
if(WLA3_NATIVE)
  add_compile_options(-march=native)
endif()
if(WLA3_SANITIZE)
  string(REPLACE ";" "," _wla3_san "${WLA3_SANITIZE}")
  add_compile_options(-fsanitize=${_wla3_san} -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=${_wla3_san})
endif()
# Fuzzing: coverage for libFuzzer in every translation unit; the fuzz targets alone link
# the fuzzer's main (tests/fuzz/CMakeLists.txt).
if(WLA3_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

function(wla3_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC_LIBS;PRIVATE_LIBS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                     PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(${name} PUBLIC ${ARG_PUBLIC_LIBS} PRIVATE ${ARG_PRIVATE_LIBS})
  wla3_apply_flags(${name})
endfunction()

function(wla3_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS})
  wla3_apply_flags(${name})
endfunction()

function(wla3_unit_test name)
  cmake_parse_arguments(ARG "SERIAL" "TIMEOUT" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  # SERIAL: ctest runs these tests alone (RUN_SERIAL), for tests that load every core
  # and would starve the latency bounds of the tests beside them.
  set(serial FALSE)
  if(ARG_SERIAL)
    set(serial TRUE)
  endif()
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  wla3_apply_flags(${name})
  gtest_discover_tests(${name}
    DISCOVERY_TIMEOUT 60
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT} RUN_SERIAL ${serial}
               ENVIRONMENT "WLA3_REPO_DIR=${WLA3_REPO_DIR}")
  # One variable only: gtest_discover_tests passes PROPERTIES through as separate
  # arguments, so a ';'-list would be read as a property name. Tests find the build's
  # bin/ beside their own binary (tests/support).
endfunction()
