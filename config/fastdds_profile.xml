<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast initial discovery: ten announcements 0.1 s apart cap process-start-to-match at about
     0.3 s on loopback (the default left about 40 % of starts waiting ~2.6 s). The periodic lease
     announcement stays at Fast DDS's default 3 s: at 0.2 s every one of the graph's 15 participants
     announced itself to all the others 5 times a second, 1-1.5 % of a core per process of pure
     discovery traffic (issue 15). Discovery range is set to LOCALHOST by
     ROS_AUTOMATIC_DISCOVERY_RANGE in the environment. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="mcss_fast_discovery" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>10</count>
              <period><sec>0</sec><nanosec>100000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>3</sec><nanosec>0</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
