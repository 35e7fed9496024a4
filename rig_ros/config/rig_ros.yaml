# Settings of rig_monitor (rig_ros): it records what goes over the rig's topics during
# a run and computes the run's metrics from it (the keys of `rigctl simulate --json`).
rig_monitor:
  ros__parameters:
    time_mode: lockstep        # lockstep: stamps are k h from 0, the run ends with sample N;
                               # realtime: indexed from the first sample, ends on SIGINT/SIGTERM
    scenario: fig3             # where the metric window and the VRF reference come from
    metrics_path: ""           # write the metrics (JSON) here; also printed on stdout
    samples_path: ""           # write every sample (CSV) here
    grace_s: 1.0               # realtime: end this long (+ the converter delay) after the last sample
    lockstep_grace_s: 5.0      # lockstep: once the last sample is in, end after this long without
                               # a message (above Fast DDS's 3 s heartbeat, which paces the repair
                               # of a message lost on the way)
    diagnostics_period_s: 1.0  # wall s between /diagnostics messages
