wla3_unit_test(collective_test
  SOURCES allreduce_test.cc overlapped_allreduce_test.cc reduce_broadcast_test.cc membership_test.cc dds_transport_test.cc
    shm_transport_test.cc stable_mapping_test.cc
  LIBS wla3_collective wla3_test_support
  TIMEOUT 60)
# stable_mapping.h is private to the DDS transport (core/collective/transport/dds).
target_include_directories(collective_test PRIVATE ${CMAKE_SOURCE_DIR}/core/collective/transport/dds)
