wla3_unit_test(collective_test
  SOURCES allreduce_test.cc overlapped_allreduce_test.cc reduce_broadcast_test.cc membership_test.cc dds_transport_test.cc
    shm_transport_test.cc
  LIBS wla3_collective wla3_test_support
  TIMEOUT 60)
