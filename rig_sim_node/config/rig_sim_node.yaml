# Settings of rig_sim_node. The rig's own parameters (plant.*, bit.*, run.*, ...)
# come from rig_core's config/rig.yaml and the run's --params-file.
rig_sim_node:
  ros__parameters:
    time_mode: lockstep        # lockstep: this node owns time (publishes /clock, waits for
                               # each sample's torque); realtime: wall-clock timer, torque held
    expected_readers: "/rig/encoders=1"  # TOPIC=N,...: readers each published topic needs before
                               # this node publishes on it (run_rig.sh counts its observers)
    patience_s: 2.0            # lockstep: wall s without a sample's torque before saying so
    max_lead_samples: 50       # lockstep: how far (samples) we may run ahead of the controller
    report_path: ""            # realtime: write timing statistics (JSON) to this file
    diagnostics_period_s: 1.0  # wall s between /diagnostics messages
    reader_check_period_s: 0.05  # lockstep, while waiting: how often to look for a new reader
