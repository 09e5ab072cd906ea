# Test folders mirror the source folders (tests/unit/core/tensor pins core/tensor).
# A folder is picked up as soon as it has a CMakeLists.txt.
set(WLA3_TEST_FOLDERS
  support
  unit/core/common unit/core/catalogue unit/core/http unit/core/dds unit/core/tensor unit/core/nn unit/core/models
  unit/core/models/lacwm unit/core/models/gpm
  unit/core/data unit/core/collective unit/core/stages unit/coordinator unit/worker
  unit/core/jobs unit/services unit/clients/cli unit/clients/g1sim unit/idl
  lint integration fault soak bench)
foreach(folder IN LISTS WLA3_TEST_FOLDERS)
  if(folder STREQUAL "bench" AND NOT WLA3_BUILD_BENCH)
    continue()
  endif()
  if(NOT folder STREQUAL "bench" AND NOT WLA3_BUILD_TESTS)
    continue()
  endif()
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/CMakeLists.txt)
    add_subdirectory(${folder})
  endif()
endforeach()
