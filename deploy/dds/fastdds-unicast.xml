<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of Panoptes for a site spread over several hosts where
  multicast is not allowed: discovery by unicast to a fixed list of peer
  hosts, UDP on this host's site interface only, no multicast sent.

  Fill in before use (docs/multi-host.md). Fast DDS does not expand
  environment variables in its XML, so each host gets its own copy:
  - @HOST_ADDRESS@: this host's address on the site network (the only
    interface Fast DDS uses and announces).
  - @PEER_ADDRESS@: the locator line carrying it is copied once per host of
    the site (this host may be in the list too).
  deploy/dds/render-profile.sh fills both from its options; deploy/lab.sh
  renders one copy per lab host that way.

  Settings kept from the loopback profile (fastdds-loopback.xml): 4 MB UDP
  socket buffers (untuned Fast DDS lost 7-69% of 1 MB best-effort samples;
  the kernel caps them at net.core.rmem_max / wmem_max, so raise those to
  4194304 on every host), and no shared-memory transport (nodes of one host
  talk UDP too: a killed and restarted node was heard late or never by its
  Fast DDS peers through shared memory; docs/dds.md).
  An empty metatraffic unicast locator makes Fast DDS listen for discovery
  on the whitelisted interface without joining the multicast group, so
  nothing multicast is sent. maxInitialPeersRange 10: each peer is probed on
  the discovery ports of participant ids 0..9 (UDP port 7410 + 250 * D +
  2 * id on domain id D; data on the next port up). Raise it if a host
  runs more than 10 nodes.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>panoptes_udp</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>10</maxInitialPeersRange>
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
          <metatrafficUnicastLocatorList>
            <locator/>
          </metatrafficUnicastLocatorList>
          <initialPeersList>
            <locator><udpv4><address>@PEER_ADDRESS@</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
