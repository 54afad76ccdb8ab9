<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS profile of the graph's nodes (bringup and every node set
  FASTRTPS_DEFAULT_PROFILES_FILE to this file unless FASTRTPS_DEFAULT_PROFILES_FILE or
  FASTDDS_DEFAULT_PROFILES_FILE is set already).

  A reliable writer repairs a sample its reader missed (a shared-memory queue that was full
  on a busy machine) only after its next heartbeat, and the reader delivers nothing of that
  topic until then. Fast DDS's default heartbeat period is 3 s: a lockstep plant held for
  its recorder stood still that long. 0.1 s repairs within a tenth of a second; heartbeats
  go out only while a writer has samples a reader has not acknowledged.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <publisher profile_name="bike_lean_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </publisher>
</profiles>
