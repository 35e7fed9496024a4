# Settings of smc_controller_node. The controller's gains and its switching schedule
# (controller.*) are the rig's parameters, from rig_core's config/rig.yaml and the
# run's --params-file.
smc_controller_node:
  ros__parameters:
    time_mode: lockstep        # lockstep: samples are indexed by stamp (t = k h from 0);
                               # realtime: from the first sample received
    expected_subscribers: 1    # readers of /rig/torque_command to wait for before publishing
