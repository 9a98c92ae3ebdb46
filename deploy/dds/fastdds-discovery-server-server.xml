<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the site's discovery server itself (the clients use
  fastdds-discovery-server.xml):
      fast-discovery-server -x fastdds-discovery-server-server.xml
  Server id 0 (the GUID prefix below), listening for its clients on
  @SERVER_ADDRESS@ UDP 11811, and with its own data port, 11812, on that
  address only: left to itself the server takes 0.0.0.0 on 7411, the data
  port of a participant with id 0, on the host where clients run beside
  it. Open UDP 11811-11812 on the server host.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>panoptes_udp</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList>
          <address>@SERVER_ADDRESS@</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="panoptes_discovery_server" is_default_profile="true">
      <rtps>
        <prefix>44.53.00.5f.45.50.52.4f.53.49.4d.41</prefix>
        <userTransports>
          <transport_id>panoptes_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>@SERVER_ADDRESS@</address><port>11812</port></udpv4></locator>
        </defaultUnicastLocatorList>
        <builtin>
          <discovery_config>
            <discoveryProtocol>SERVER</discoveryProtocol>
          </discovery_config>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>@SERVER_ADDRESS@</address><port>11811</port></udpv4></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
