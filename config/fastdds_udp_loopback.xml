<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS on UDP over the loopback interface only, no shared memory: the transport of the
  test session (test/conftest.py) and the one to use when a node of the loop may die.

  With shared memory, a process killed inside one of Fast DDS's port locks leaves the lock
  held: every process that sends to that port waits 1 s (a lock timeout fixed when Fast DDS
  is built) before the port is dropped, and its sends wait behind it. Measured here: the
  live readers of joint_states got nothing for 1.02 s after a controller was SIGKILLed, and
  the pendulum fell to 0.29 rad (docs/reliability.md).

  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST makes rmw_fastrtps add shared memory whatever
  FASTDDS_BUILTIN_TRANSPORTS says, so use this profile with the range SYSTEM_DEFAULT:
    export FASTRTPS_DEFAULT_PROFILES_FILE=$(ros2 pkg prefix iwip_rise_ros)/share/iwip_rise_ros/config/fastdds_udp_loopback.xml
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
  Participants find each other through the loopback peers (up to 32 on one ROS_DOMAIN_ID).

  Each participant announces itself every 0.5 s, not Fast DDS's 3 s: a new participant (a
  command line verb) otherwise waited up to a whole period to learn of a running node whose
  answer to its first announcements it missed. Measured here, 12 `iwip param get`s each
  against a running rise_controller: the node found after at most 2.48 s (3 s period),
  0.97 s (1 s), 0.39 s (0.5 s). The cost is two small packets a second per participant and
  peer port.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>udp_loopback</transport_id>
        <type>UDPv4</type>
        <interfaceWhiteList><address>127.0.0.1</address></interfaceWhiteList>
        <maxInitialPeersRange>32</maxInitialPeersRange>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="udp_loopback_only" is_default_profile="true">
      <rtps>
        <useBuiltinTransports>false</useBuiltinTransports>
        <userTransports><transport_id>udp_loopback</transport_id></userTransports>
        <builtin>
          <discovery_config>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
          <initialPeersList>
            <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
          </initialPeersList>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
