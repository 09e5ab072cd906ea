wla3_idl(TARGET wla3_idl_dds_test_types IDL ${CMAKE_CURRENT_SOURCE_DIR}/dds_test_types.idl)
wla3_unit_test(dds_test
  SOURCES participant_test.cc endpoint_test.cc rpc_test.cc discovery_server_test.cc
    shm_janitor_test.cc security_test.cc
  LIBS wla3_dds wla3_idl_dds_test_types wla3_test_support
  TIMEOUT 60)
target_compile_definitions(dds_test PRIVATE WLA3_DDS_PROFILES_DIR="${CMAKE_SOURCE_DIR}/deploy/dds")
