# Settings of smc_controller_node. The controller's gains and its switching schedule
# (controller.*) are the rig's parameters, from rig_core's config/rig.yaml and the
# run's --params-file.
smc_controller_node:
  ros__parameters:
    time_mode: lockstep        # lockstep: samples are indexed by stamp (t = k h from 0);
                               # realtime: from the first sample received
    expected_readers: "/rig/torque_command=1"  # TOPIC=N,...: readers each published topic needs before
                               # this node publishes on it (run_rig.sh counts its observers)
