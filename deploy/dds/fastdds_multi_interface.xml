<?xml version="1.0" encoding="UTF-8"?>
<!-- fdp Fast DDS 2.9 participant profile for a graph spread over several hosts: UDPv4 on the
     interfaces listed in ParticipantOptions::interfaces (IPv4 addresses; all interfaces when the
     list is empty), multicast discovery plus the unicast peers in ParticipantOptions::peers,
     short participant lease. @FDP_PROFILE@, @FDP_FAST_WHITELIST@ and @FDP_FAST_PEERS@ are
     replaced at load time by transport/. Loaded before any default QoS is read. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>@FDP_PROFILE@_udp</transport_id>
        <type>UDPv4</type>
        <maxInitialPeersRange>32</maxInitialPeersRange>
        @FDP_FAST_WHITELIST@
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="@FDP_PROFILE@">
      <rtps>
        <userTransports>
          <transport_id>@FDP_PROFILE@_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
        <builtin>
          <discovery_config>
            <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
          @FDP_FAST_PEERS@
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
