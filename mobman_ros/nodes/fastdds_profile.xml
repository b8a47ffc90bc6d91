<?xml version="1.0" encoding="UTF-8" ?>
<!--
  mobman_ros's Fast DDS defaults (mobman_ros/nodes/dds_profile.py loads this file in every
  mobman node and test process unless FASTRTPS_DEFAULT_PROFILES_FILE or
  FASTDDS_DEFAULT_PROFILES_FILE names another).

  A reliable writer repairs a lost sample when a reader answers its heartbeat. Fast DDS's
  default heartbeat period is 3 s: a stop plan, an obstacle or a path that a loaded reader
  dropped arrived 1.2 to 2.6 s late (README, Benchmarks 6f). With 0.1 s it arrived within
  0.07 s. Only the period changes; every QoS policy still comes from the code.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="mobman_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
