<?xml version="1.0" encoding="UTF-8"?>
<!-- Short discovery announcements: caps process-start-to-match at about 0.3 s on loopback
     (the default period left about 40 % of starts waiting ~2.6 s). Discovery range is set to
     LOCALHOST by ROS_AUTOMATIC_DISCOVERY_RANGE in the environment. -->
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
            <leaseAnnouncement><sec>0</sec><nanosec>200000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
