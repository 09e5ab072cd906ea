# Checks of the source tree itself, run by ctest like any test.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
# No include cycle between modules, no stage that includes a DDS header.
add_test(NAME include_cycles
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/include_cycles.py ${WLA3_REPO_DIR})
# The check fails where it must: a small tree with a cycle, a pimpl pair and a breach.
add_test(NAME include_cycles_finds_what_it_must
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/include_cycles_test.sh)
set_tests_properties(include_cycles include_cycles_finds_what_it_must PROPERTIES
  LABELS unit TIMEOUT 60)
