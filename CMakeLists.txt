cmake_minimum_required(VERSION 3.25)
project(wla3 VERSION 0.1.0 LANGUAGES C CXX)

# Options. Each one is reported by every binary's --version.
option(WLA3_NATIVE "Compile for this machine's CPU (-march=native)" ON)
option(WLA3_WERROR "Treat compiler warnings as errors in wla3's own code" OFF)
set(WLA3_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address;undefined' or 'thread'")
option(WLA3_BUILD_TESTS "Build unit, integration and fault tests" ON)
option(WLA3_BUILD_BENCH "Build benchmarks under tests/bench" ON)
option(WLA3_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; every library instrumented)" OFF)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(GNUInstallDirs)
include(Wla3Helpers)
include(Wla3Idl)

find_package(Threads REQUIRED)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenSSL 3 REQUIRED)
find_package(tinyxml2 REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
if(WLA3_BUILD_TESTS OR WLA3_BUILD_BENCH)
  find_package(GTest REQUIRED)
  enable_testing()
  include(GoogleTest)
endif()

# One folder, one target (DESIGN.md §2). A folder that is not there yet is skipped
# so that the tree builds at every stage of its growth.
set(WLA3_FOLDERS
  idl
  core/common core/catalogue core/http core/dds core/tensor core/nn core/models core/data core/collective
  core/stages
  core/jobs coordinator worker services clients/cli clients/g1sim)
foreach(folder IN LISTS WLA3_FOLDERS)
  if(EXISTS ${CMAKE_SOURCE_DIR}/${folder}/CMakeLists.txt)
    add_subdirectory(${folder})
  endif()
endforeach()

include(Wla3Install)

if(WLA3_BUILD_TESTS OR WLA3_BUILD_BENCH)
  add_subdirectory(tests)
endif()
if(WLA3_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
