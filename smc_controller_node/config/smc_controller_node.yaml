# Settings of smc_controller_node. The controller's gains and its switching schedule
# (controller.*) are the rig's parameters, from rig_core's config/rig.yaml and the
# run's --params-file.
smc_controller_node:
  ros__parameters:
    time_mode: lockstep        # lockstep: samples are indexed by stamp (t = k h from 0);
                               # realtime: from the first sample received
    expected_readers: ""       # TOPIC=N,...: readers each published topic needs before
                               # this node publishes on it; "" = its readers in the loop
                               # (rig_core.topics; run_rig.sh counts the observers too)
    expected_writers: ""       # TOPIC=NODE,...: the only node each topic is taken from; any
                               # other writer's messages are rejected (run_rig.sh sets it;
                               # "" = any writer)
    stale_samples: 50          # realtime: periods without a sample before the open-loop torque
                               # (0.5 s at 100 Hz: above the host stalls seen here, ~0.2 s, and
                               # the converter's 0.4 s delay, within which nothing can act)
    resend_samples: 64         # lockstep: commands kept to resend to a restarted converter
                               # (at least rig_sim_node's max_lead_samples)
    reader_check_period_s: 0.05  # lockstep: how often to look for a new reader of commands
    diagnostics_period_s: 1.0  # wall s between /diagnostics messages
    report_path: ""            # write what was sent and received per topic (JSON) here, for the
                               # run's check
