# wla3_collective: allreduce, reduce and broadcast of flat float buffers, membership
# generations, and their transports: in-process (tests), POSIX shared-memory rings (one
# host), Fast DDS data-sharing (one host) and Fast DDS over UDP (between hosts).
wla3_library(wla3_collective
  SOURCES
    src/communicator.cc src/internal.cc
    src/allreduce.cc src/overlapped_allreduce.cc src/reduce.cc src/broadcast.cc
    src/membership.cc
    transport/inproc/inproc_transport.cc
    transport/dds/dds_transport.cc transport/dds/qos.cc transport/dds/stable_mapping.cc
    transport/shm/shm_transport.cc transport/factory.cc
  PUBLIC_LIBS wla3_common
  PRIVATE_LIBS wla3_dds wla3_idl_collective wla3_control_topics fastrtps fastcdr rt)

