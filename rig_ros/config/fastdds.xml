<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the rig's runs (run_rig.sh sets FASTRTPS_DEFAULT_PROFILES_FILE to
     it unless set). A short participant lease: a node that dies without saying goodbye
     (kill -9, a crash) is dropped by the others within 2 s, so that the reliable,
     keep-all writers stop keeping messages for its readers and a restarted node can
     take its place. (Fast DDS's default lease is 20 s.) -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="rig_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>2</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>500000000</nanosec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
