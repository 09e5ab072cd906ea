# Each area's fault tests live in tests/fault/<area>.cmake (spine.cmake, collective.cmake, ...),
# included here, so that areas do not share one list.
file(GLOB wla3_fault_parts CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cmake)
foreach(part IN LISTS wla3_fault_parts)
  include(${part})
endforeach()
