<?xml version="1.0" encoding="UTF-8"?>
<!-- wla3 "secure" profile: DDS Security on Fast DDS's built-in plugins (docs/security.md).
     Transports as "lan": UDPv4 with 4 MiB socket buffers, and shared memory between the
     processes of one host. Discovery is simple (multicast): Fast DDS 2.9 cannot put
     secure participants behind a discovery server (2.10 can), so a --discovery-server
     is refused on this profile. The plugins and the bundle's
     files (--security-dir, --identity) are set by the code from the command line
     (core/dds/security.cc); what is protected, and how, is the signed governance that
     deploy/security/make-pki writes. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>wla3_secure_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>wla3_secure_shm</transport_id>
        <type>SHM</type>
        <segment_size>67108864</segment_size>
        <maxMessageSize>4194304</maxMessageSize>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="wla3_secure">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports>
          <transport_id>wla3_secure_udp</transport_id>
          <transport_id>wla3_secure_shm</transport_id>
        </userTransports>
        <sendSocketBufferSize>4194304</sendSocketBufferSize>
        <listenSocketBufferSize>4194304</listenSocketBufferSize>
      </rtps>
    </participant>
  </profiles>
</dds>
