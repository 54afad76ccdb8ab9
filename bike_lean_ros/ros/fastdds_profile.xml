<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile of the graph's own processes (bike_lean_ros.ros.runtime.dds_profile).
  Two periods, nothing else:
  - a reliable writer's heartbeat every 20 ms instead of Fast DDS's default 3 s. A
    subscriber acknowledges what it has, and asks again for what DDS lost on the way, only
    when a heartbeat comes: with 3 s, a stop that waits for the last tick to be acknowledged
    waits seconds, and a lost message holds back a reliable reader's later ones as long.
  - a participant's announcement every 250 ms instead of 3 s. A participant that starts
    hears at once of those already there only when one of them announces itself: with 3 s,
    a graph started beside a waiting probe or tool finds it up to 3 s later, after a quick
    lockstep run has ended.
  The rest of the participant (discovery range, peers, transports) stays as the rmw sets it
  from ROS_AUTOMATIC_DISCOVERY_RANGE; the ROS QoS of each publisher (history, reliability,
  durability) still applies over the writers' profile.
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
  <participant profile_name="bike_lean_ros_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>250000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
