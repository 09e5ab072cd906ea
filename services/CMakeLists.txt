# wla3_policy_service: the policy service as a library (engine: per-robot latest-wins
# queue, input and output checks, real-time chunking, timing; server: the DDS wiring;
# the zero-compute policy; the GPM policy over the models library's inference API).
# wla3-policy: the binary (docs/policy.md).
find_package(CLI11 REQUIRED)

set(wla3_policy_sources
  src/embodiment.cc src/checks.cc src/rtc.cc src/engine.cc src/zero_policy.cc src/server.cc
  src/metrics_page.cc src/observation_sample.cc)
# The GPM policy needs the models library (its GPM inference API).
set(wla3_policy_have_gpm OFF)
if(TARGET wla3_models)
  list(APPEND wla3_policy_sources src/gpm_policy.cc)
  set(wla3_policy_have_gpm ON)
endif()

wla3_library(wla3_policy_service
  SOURCES ${wla3_policy_sources}
  PUBLIC_LIBS wla3_common wla3_robot_topics wla3_idl_robot
  PRIVATE_LIBS wla3_catalogue wla3_dds wla3_robot_qos wla3_idl_policy wla3_http)
if(wla3_policy_have_gpm)
  target_link_libraries(wla3_policy_service PRIVATE wla3_models)
  target_compile_definitions(wla3_policy_service PUBLIC WLA3_POLICY_HAVE_GPM=1)
endif()

wla3_executable(wla3-policy SOURCES src/main.cc LIBS wla3_policy_service wla3_dds CLI11::CLI11)
