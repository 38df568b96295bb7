<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS participant settings `fmfc launch` gives every node (via
     FASTRTPS_DEFAULT_PROFILES_FILE, unless the user set a profile file): a participant
     that dies without saying goodbye (SIGKILL) leaves the graph after 2 s instead of
     Fast DDS's default 20 s, so the simulator can name a missing node quickly.
     Discovery range stays as ROS_AUTOMATIC_DISCOVERY_RANGE sets it.
     A reliable writer heartbeats every 0.1 s instead of Fast DDS's default 3 s: readers
     acknowledge on a heartbeat, so a node that waits at its end until every reader has
     acknowledged what it sent (the simulator, the bag player) waited up to 3 s.
     A participant listens over UDP only (discovery and data, every interface, Fast DDS's
     port formula), not on a shared-memory port, which LOCALHOST would add: a process
     SIGKILLed while it held a port's lock left the lock held, every live participant
     that then sent to that port (a heartbeat, a sample) waited 1 s on it, thread after
     thread, with its other sends queued behind, and the simulator let a live node's lease
     run out and named it gone (docs/graph.md). It still sends over shared memory to a
     peer that listens there (a node without this profile). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="fmfc_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>2</sec><nanosec>0</nanosec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
        </discovery_config>
        <metatrafficUnicastLocatorList>
          <locator><udpv4/></locator>
        </metatrafficUnicastLocatorList>
      </builtin>
      <defaultUnicastLocatorList>
        <locator><udpv4/></locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
  <data_writer profile_name="fmfc_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
