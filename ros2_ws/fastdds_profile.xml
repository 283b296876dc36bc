<?xml version="1.0" encoding="UTF-8" ?>
<!-- Faster discovery on loopback (set as FASTRTPS_DEFAULT_PROFILES_FILE by env.sh): more and
     quicker initial announcements and a 0.5 s announcement period instead of 3 s. Measured by
     `make bench BENCH=discovery` (5 late-started nodes, 2 busy cores): first message after start
     0.75 s mean / 0.88 s max with this profile, 1.75 s mean / 2.84 s max without. -->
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
