<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the graph's own processes (bike_lean_ros.ros.runtime.dds_profile):
  a reliable writer's heartbeat every 20 ms instead of Fast DDS's default 3 s. A subscriber
  acknowledges what it has, and asks again for what DDS lost on the way, only when a
  heartbeat comes: with 3 s, a stop that waits for the last tick to be acknowledged waits
  seconds, and a lost message holds back a reliable reader's later ones as long. Only the
  writers' default profile: the participant (discovery, transports,
  ROS_AUTOMATIC_DISCOVERY_RANGE) stays as the rmw sets it; the ROS QoS of each publisher
  (history, reliability, durability) still applies over it.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="bike_lean_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>20000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
