<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile the launcher gives the graph's processes on one machine (quad_sitl.launch.graph,
  child_env: FASTRTPS_DEFAULT_PROFILES_FILE, unless the environment names a profile already, as
  config/fastdds_udp.xml for two hosts). Transports stay Fast DDS's defaults (shared memory, UDP).

  * Writers heartbeat every 50 ms instead of Fast DDS's default 3 s. A reliable reader delivers in
    order: when a sample is lost (a busy reader's shared-memory port full: the launcher's listener
    while it records and serves Foxglove), everything after it from that writer waits until the
    writer's next heartbeat brings the repair. With 3 s, a lost /diagnostics report made a healthy
    node look hung to the launcher (no report for 5 s), and a lost control message stopped a
    lockstep graph for seconds. docs/performance.md has the measurements.
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="quad_local_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
