<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS default profile of Panoptes: all traffic stays on this host.
  UDP only on 127.0.0.1 (4 MB socket buffers: untuned Fast DDS lost 7-69% of
  1 MB best-effort samples, docs/dds.md), discovery by unicast to 127.0.0.1
  only. No shared-memory transport: with it, a node SIGKILLed and started
  again was heard by its Fast DDS peers 2-4.4 s after its start instead of
  0.05-1.05 s (Fast DDS 2.9.1 waits out the dead process's ports), and once
  (fault e2e test, CI) fusion never heard the restarted tracker again while
  a Cyclone peer did (docs/dds.md, "Shared memory and a killed node").
  maxInitialPeersRange 120: every participant id a domain has room for
  (0..119) is probed on 127.0.0.1, so any number of nodes on one host find
  each other (the default 4 missed the 6th node of the demo; 40 missed the
  41st participant: a host of 20 cameras, or a process that had opened 40
  participants in its life, since Fast DDS does not reuse a closed one's id).
  Discovery: announcements every second (default 3 s) and 10 initial ones
  200 ms apart, lease 10 s: a restarted node (a tracker killed and started
  again) was found by its Fast DDS peers only at the next periodic
  announcement, up to 3 s later (the fault e2e test measured 2.5 s).
  Multi-host profiles (unicast peers, discovery server) are beside this file.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>panoptes_udp_lo</transport_id>
        <type>UDPv4</type>
        <sendBufferSize>4194304</sendBufferSize>
        <receiveBufferSize>4194304</receiveBufferSize>
        <maxInitialPeersRange>120</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
      </transport_descriptor>
    </transport_descriptors>

    <participant profile_name="panoptes" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>panoptes_udp_lo</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration>
              <sec>10</sec>
            </leaseDuration>
            <leaseAnnouncement>
              <sec>1</sec>
            </leaseAnnouncement>
            <initialAnnouncements>
              <count>10</count>
              <period>
                <nanosec>200000000</nanosec>
              </period>
            </initialAnnouncements>
          </discovery_config>
          <initialPeersList>
            <locator>
              <udpv4>
                <address>127.0.0.1</address>
              </udpv4>
            </locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
