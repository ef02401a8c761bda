<?xml version="1.0" encoding="UTF-8"?>
<!-- fdp Cyclone DDS 0.10 domain configuration for a graph spread over several hosts: the
     interfaces in ParticipantOptions::interfaces (names or addresses; Cyclone's automatic choice
     when empty), multicast only without peers (@FDP_CYCLONE_MULTICAST@), the unicast peers in ParticipantOptions::peers, short
     participant lease, GenerateKeyhash on (needed for dispose/unregister with Fast DDS).
     @FDP_CYCLONE_INTERFACES@ and @FDP_CYCLONE_PEERS@ are replaced at load time. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        @FDP_CYCLONE_INTERFACES@
      </Interfaces>
      <AllowMulticast>@FDP_CYCLONE_MULTICAST@</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>32</MaxAutoParticipantIndex>
      <Peers>
        @FDP_CYCLONE_PEERS@
      </Peers>
      <LeaseDuration>2s</LeaseDuration>
    </Discovery>
    <Internal>
      <GenerateKeyhash>true</GenerateKeyhash>
    </Internal>
  </Domain>
</CycloneDDS>
