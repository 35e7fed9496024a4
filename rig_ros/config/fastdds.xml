<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of the rig's runs (run_rig.sh sets FASTRTPS_DEFAULT_PROFILES_FILE to
     it unless set). A shorter participant lease: a node that dies without saying
     goodbye (kill -9, a crash) is dropped by the others within 5 s, so that the
     reliable, keep-all writers stop keeping messages for its readers before their
     history fills (with Fast DDS's default 20 s, a run resumed after a restart failed
     with "cannot publish data"). Not shorter: a node frozen for longer than the lease
     (a host stall, SIGSTOP) is taken for dead and loses what was sent meanwhile.
     Writers: a heartbeat every 100 ms instead of Fast DDS's 3 s. A reliable reader asks
     for what it missed when it hears a heartbeat, so this paces the repair of a message
     lost on the way (a reader that was frozen, a full buffer): with 3 s, the run stalled
     for seconds at each loss. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="rig_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>5</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>1</sec>
          </leaseAnnouncement>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="rig_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>100000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
