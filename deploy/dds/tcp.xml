<?xml version="1.0" encoding="UTF-8"?>
<!-- wla3 "tcp" profile: networks where UDP or multicast is blocked.
     TCPv4 only. Every process listens on WLA3_TCP_PORT (set per process; 0 lets the
     process only connect out) and discovers through a discovery server reached over
     TCP at WLA3_DISCOVERY_SERVER ("ip:port"); start it with
         fastdds discovery -x deploy/dds/tcp-server.xml
     after setting the server's address in that file. A process that must be reachable
     by others (coordinator, workers) needs its own WLA3_TCP_PORT. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>wla3_tcp</transport_id>
        <type>TCPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="wla3_tcp">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>wla3_tcp</transport_id>
        </userTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
