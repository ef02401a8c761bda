<?xml version="1.0" encoding="UTF-8"?>
<!-- fdp Fast DDS 2.9 participant profile: loopback only (127.0.0.1), UDPv4 only (no shared
     memory, so nothing is left in /dev/shm after a crash; cross-vendor traffic is UDP anyway),
     unicast discovery through the initial peer 127.0.0.1, short participant lease.
     Loaded by transport/ with load_XML_profiles_string() BEFORE any default QoS is read
     (DESIGN.md §4). @FDP_PROFILE@ is replaced by a unique profile name at load time;
     the lease below is overridden by ParticipantOptions::participant_lease. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>@FDP_PROFILE@_udp</transport_id>
        <type>UDPv4</type>
        <!-- initial peer 127.0.0.1 without port: probe participant ids 0..31 -->
        <maxInitialPeersRange>32</maxInitialPeersRange>
        <interfaceWhiteList>
          <address>127.0.0.1</address>
        </interfaceWhiteList>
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
            <initialAnnouncements>
              <count>5</count>
              <period><sec>0</sec><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
          </discovery_config>
          <avoid_builtin_multicast>true</avoid_builtin_multicast>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
          <metatrafficUnicastLocatorList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </metatrafficUnicastLocatorList>
        </builtin>
        <defaultUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </defaultUnicastLocatorList>
      </rtps>
    </participant>
  </profiles>
</dds>
