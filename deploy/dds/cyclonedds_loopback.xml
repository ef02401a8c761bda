<?xml version="1.0" encoding="UTF-8"?>
<!-- fdp Cyclone DDS 0.10 domain configuration: loopback only. Interface lo, no multicast,
     automatic participant index with unicast discovery through peer 127.0.0.1, short
     participant lease, and GenerateKeyhash so dispose/unregister of keyed topics cross to
     Fast DDS correctly (DESIGN.md §4). Passed by transport/ to dds_create_domain(). -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        <Peer address="127.0.0.1"/>
      </Peers>
      <LeaseDuration>2s</LeaseDuration>
    </Discovery>
    <Internal>
      <GenerateKeyhash>true</GenerateKeyhash>
    </Internal>
  </Domain>
</CycloneDDS>
