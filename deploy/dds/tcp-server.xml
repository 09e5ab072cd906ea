<?xml version="1.0" encoding="UTF-8"?>
<!-- Discovery server for the wla3 "tcp" profile:
         fast-discovery-server -x deploy/dds/tcp-server.xml
     (or `fastdds discovery -x ...`). It listens on TCP 127.0.0.1:11812; for a cluster,
     replace 127.0.0.1 with the server host's address and 11812 with the port of your
     choice, and give every process WLA3_DISCOVERY_SERVER=<address>:<port>. The prefix is
     the well-known one of server id 0, which wla3 processes expect. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>wla3_tcp_server</transport_id>
        <type>TCPv4</type>
        <listening_ports><port>11812</port></listening_ports>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="wla3_tcp_discovery_server" is_default_profile="true">
      <rtps>
        <prefix>44.53.00.5f.45.50.52.4f.53.49.4d.41</prefix>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports><transport_id>wla3_tcp_server</transport_id></userTransports>
        <builtin>
          <discovery_config><discoveryProtocol>SERVER</discoveryProtocol></discovery_config>
          <metatrafficUnicastLocatorList>
            <locator>
              <tcpv4><address>127.0.0.1</address><physical_port>11812</physical_port><port>11812</port></tcpv4>
            </locator>
          </metatrafficUnicastLocatorList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
