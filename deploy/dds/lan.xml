<?xml version="1.0" encoding="UTF-8"?>
<!-- wla3 "lan" profile: processes on several hosts.
     UDPv4 with 4 MiB socket buffers; discovery through a discovery server (no multicast
     needed). The server address comes from the command line or WLA3_DISCOVERY_SERVER,
     e.g. "10.0.0.1:11811"; start the server with
         fastdds discovery -i 0 -l 10.0.0.1 -p 11811
     Shared memory stays on so that processes on the same host still use it. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>wla3_lan_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>wla3_lan_shm</transport_id>
        <type>SHM</type>
        <segment_size>67108864</segment_size>
        <maxMessageSize>4194304</maxMessageSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="wla3_lan">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>wla3_lan_udp</transport_id>
          <transport_id>wla3_lan_shm</transport_id>
        </userTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
      </rtps>
    </participant>
  </profiles>
</dds>
