<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant settings `fmfc launch` gives every node (via
     FASTRTPS_DEFAULT_PROFILES_FILE, unless the user set a profile file): a participant
     that dies without saying goodbye (SIGKILL) leaves the graph after 2 s instead of
     Fast DDS's default 20 s, so the simulator can name a missing node quickly.
     Discovery range and transports stay as ROS_AUTOMATIC_DISCOVERY_RANGE sets them.
     A reliable writer heartbeats every 0.1 s instead of Fast DDS's default 3 s: readers
     acknowledge on a heartbeat, so a node that waits at its end until every reader has
     acknowledged what it sent (the simulator, the bag player) waited up to 3 s. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="fmfc_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="fmfc_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
