<?xml version="1.0" encoding="UTF-8" ?>
<!-- Faster discovery on loopback (set as FASTRTPS_DEFAULT_PROFILES_FILE by env.sh): more and
     quicker initial announcements and a 0.5 s announcement period instead of 3 s. Measured with
     15 late-started nodes: first message after start 1.30 s on average instead of 2.18 s. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="airhockey_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <initialAnnouncements>
              <count>20</count>
              <period><nanosec>50000000</nanosec></period>
            </initialAnnouncements>
            <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
