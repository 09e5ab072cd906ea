# Each area's integration tests live in tests/integration/<area>.cmake (spine.cmake, collective.cmake, ...),
# included here, so that areas do not share one list.
file(GLOB wla3_integration_parts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(part IN LISTS wla3_integration_parts)
  include(${part})
endforeach()
