<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS default config of Panoptes: all traffic stays on this host.
  Bound to the loopback interface, no multicast, discovery by unicast to
  127.0.0.1 (participant indices 0..119, every one a domain has ports for,
  probed on their well-known ports: 40 capped a host at 41 participants).
  Socket buffers and message size stay at Cyclone's defaults: raising them
  made 1 MB latency worse here (docs/dds.md).
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>119</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
