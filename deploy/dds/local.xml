<?xml version="1.0" encoding="UTF-8"?>
<!-- wla3 "local" profile: every process on one host.
     Shared memory with a 64 MiB segment for bulk data (the 512 KiB builtin segment moves
     4 MiB samples at ~0.3 GB/s; 64 MiB at ~1.5 GB/s), plus UDP on loopback with 4 MiB
     socket buffers for discovery and for tools that cannot use shared memory.
     Builtin transports are off: they are slow for large samples (PLATFORM.md). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>wla3_local_shm</transport_id>
        <type>SHM</type>
        <segment_size>67108864</segment_size>
        <maxMessageSize>4194304</maxMessageSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>wla3_local_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="wla3_local">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>wla3_local_shm</transport_id>
          <transport_id>wla3_local_udp</transport_id>
        </userTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
      </rtps>
    </participant>
  </profiles>
</dds>
