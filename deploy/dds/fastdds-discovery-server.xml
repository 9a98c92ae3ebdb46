<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of Panoptes for a site of many hosts: every node is a
  CLIENT of a Fast DDS discovery server, which tells each participant about
  the others it needs; data then flows directly between the nodes, by
  unicast. No multicast, and no list of every host on every host.

  FOR FAST DDS NODES ONLY. Cyclone DDS does not speak the discovery-server
  protocol: run every node of such a site with fast dds (dds vendor
  fastdds), or give Cyclone nodes cyclonedds-unicast.xml listing every host
  (they then see only what they find by unicast themselves).

  The server (one per site; on a host every node can reach), with its
  own profile, fastdds-discovery-server-server.xml, rendered the same way:
      fast-discovery-server -x fastdds-discovery-server-server.xml
  Server id 0 has the GUID prefix 44.53.00.5f.45.50.52.4f.53.49.4d.41 used
  below (the third byte is the server id: id 1 is 44.53.01.5f...); it
  listens on UDP 11811 and takes 11812 for its data. Do not start it with
  `-l ADDRESS -p 11811` alone: it then holds 0.0.0.0 on port 7411, the data
  port of a participant with id 0, and the clients on its host got no data
  at all (Lab.FastDdsDiscoveryServer failed so, 2026-12-18; passes with
  the server's profile, 2026-12-24). Open UDP 11811-11812 on that host.

  Fill in before use (docs/multi-host.md); each host gets its own copy:
  - @HOST_ADDRESS@: this host's address on the site network.
  - @SERVER_ADDRESS@: the discovery server's address.
  deploy/dds/render-profile.sh fills both from its options.
  Transport: UDP only, 4 MB socket buffers, as fastdds-unicast.xml. No
  shared memory: through Fast DDS 2.9.1's, a node SIGKILLed and restarted
  was heard by its peers only 2-4 s after its start, and once never again
  (docs/dds.md, "Shared memory and a killed node"). A client still joins
  the default discovery multicast group (it listens; discovery goes to the
  server). An empty metatraffic unicast locator, as in fastdds-unicast.xml,
  would stop that; it was tried only while the server held port 7411 (its
  clients on that host then lost their data traffic too) and is left out.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>panoptes_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <interfaceWhiteList>
          <address>@HOST_ADDRESS@</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="panoptes" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>panoptes_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <discoveryProtocol>CLIENT</discoveryProtocol>
            <discoveryServersList>
              <RemoteServer prefix="44.53.00.5f.45.50.52.4f.53.49.4d.41">
                <metatrafficUnicastLocatorList>
                  <locator><udpv4><address>@SERVER_ADDRESS@</address><port>11811</port></udpv4></locator>
                </metatrafficUnicastLocatorList>
              </RemoteServer>
            </discoveryServersList>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
