# wla3_jobs: job specs, the stage-option schema registry, the control-plane messages and
# the transport interface with its in-process implementation. Links no DDS, tensor or
# model code, so the coordinator can validate specs and the logic can be unit-tested.
wla3_library(wla3_jobs
  SOURCES src/job_spec.cc src/spec_overrides.cc src/stage_schema.cc src/stage_schemas.cc src/stage_schemas_models.cc src/stage_schemas_tools.cc src/in_process_transport.cc
    src/path_rules.cc
  PUBLIC_LIBS wla3_common
  PRIVATE_LIBS yaml-cpp nlohmann_json::nlohmann_json)

# wla3_jobs_dds: the same transport over DDS (idl/control.idl), for the binaries, and the
# conversions between the messages and their DDS types (control_idl.h).
if(TARGET wla3_dds)
  wla3_library(wla3_jobs_dds
    SOURCES src/dds_transport.cc src/control_idl.cc
    PUBLIC_LIBS wla3_jobs wla3_dds wla3_idl_control
    PRIVATE_LIBS wla3_control_topics)
endif()
