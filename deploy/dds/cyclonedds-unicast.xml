<?xml version="1.0" encoding="UTF-8"?>
<!--
  Cyclone DDS profile of Panoptes for a site spread over several hosts
  where multicast is not allowed: discovery by unicast to a fixed list of
  peer hosts, on one interface, no multicast at all.

  Fill in before use (docs/multi-host.md):
  - One <Peer address="..."/> line per host of the site (this host may be
    in the list too). The line below carries the placeholder @PEER_ADDRESS@:
    copy it once per peer by hand, or let deploy/dds/render-profile.sh
    repeat it for a list of peers.
  - The interface is chosen at run time by Cyclone DDS itself from the
    environment: set PANOPTES_DDS_ADDRESS to this host's address on the
    site network (Cyclone expands ${...} in its configuration). The same
    file then serves every host.

  Each host may run up to 10 Cyclone participants (MaxAutoParticipantIndex
  9): each peer is probed on the discovery ports of indices 0..9 (UDP port
  7410 + 250 * D + 2 * index on domain id D; data on the next port up).
  Raise it if a host runs more nodes.
  Socket buffers and message size stay at Cyclone's defaults: raising them
  made 1 MB latency worse (docs/dds.md); a reader of 921,600
  byte frames may still want a larger receive buffer (Internal/
  SocketReceiveBufferSize) and net.core.rmem_max to allow it.
  Cyclone DDS nodes cannot use the Fast DDS discovery server: with
  fastdds-discovery-server.xml on the Fast DDS nodes, give Cyclone nodes
  this profile, listing every host.
-->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain id="any">
    <General>
      <Interfaces>
        <NetworkInterface address="${PANOPTES_DDS_ADDRESS}"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>9</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="@PEER_ADDRESS@"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
