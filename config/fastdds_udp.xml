<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for the realtime graph across hosts (README "Realtime across two hosts",
  docs/interfaces.md "Realtime across hosts"). Load it with
  FASTRTPS_DEFAULT_PROFILES_FILE=config/fastdds_udp.xml (Fast DDS 2.x, ROS 2 Jazzy).

  * UDPv4 only, builtin transports off: no shared-memory transport. Without this, two processes
    on one machine talk through /dev/shm even when they sit in different network namespaces (a
    netns does not isolate shared memory), and the "network" between them is never used.
  * Data sharing off, for the same reason (a delivery path through shared memory).
  * Writers heartbeat every 50 ms instead of Fast DDS's default 3 s: on the reliable topics that
    remain (telemetry, diagnostics, payload events) a lost packet is repaired after the next
    heartbeat, so a loss delays them by tens of milliseconds, not seconds. The control streams
    are best effort in realtime mode (quad_common/ros/interface.py) and never wait for a repair.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>quad_udpv4</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="quad_udp_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>quad_udpv4</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
    <data_writer profile_name="quad_writer" is_default_profile="true">
      <qos>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
    <data_reader profile_name="quad_reader" is_default_profile="true">
      <qos>
        <data_sharing>
          <kind>OFF</kind>
        </data_sharing>
      </qos>
    </data_reader>
  </profiles>
</dds>
