# Each area's bench tests live in tests/bench/<area>.cmake (spine.cmake, collective.cmake, ...),
# included here, so that areas do not share one list.
file(GLOB wla3_bench_parts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(part IN LISTS wla3_bench_parts)
  include(${part})
endforeach()
