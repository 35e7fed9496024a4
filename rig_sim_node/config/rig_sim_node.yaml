# Settings of rig_sim_node. The rig's own parameters (plant.*, bit.*, run.*, ...)
# come from rig_core's config/rig.yaml and the run's --params-file.
rig_sim_node:
  ros__parameters:
    time_mode: lockstep        # lockstep: this node owns time (publishes /clock, waits for
                               # each sample's torque); realtime: wall-clock timer, torque held
    expected_readers: ""       # TOPIC=N,...: readers each published topic needs before
                               # this node publishes on it; "" = its readers in the loop
                               # (rig_core.topics; run_rig.sh counts the observers too)
    expected_writers: ""       # TOPIC=NODE,...: the only node each topic is taken from; any
                               # other writer's messages are rejected (run_rig.sh sets it;
                               # "" = any writer)
    observer_settle_s: 1.0     # realtime: wall s between the last reader matched and the first
                               # sample, so that the observers' best-effort readers have matched
                               # every writer too (they drop what a writer they do not know sends)
    last_torque_grace_s: 0.5   # realtime: wall s to wait after the last step for its torque if
                               # it was late (received then, it counts late, not missing)
    patience_s: 2.0            # lockstep: wall s without a sample's torque before saying so
    max_lead_samples: 50       # lockstep: how far (samples) we may run ahead of the controller:
                               # at most max_lead_samples + 1 samples are out unanswered
                               # (run_rig.sh sets 8 for a controller of one's own: it fits a
                               # default keep-last-10 reader)
    answer_timeout_s: 0.0      # lockstep: wall s a sample may wait for its answer (its torque)
                               # before the run ends with an error naming the sample that was
                               # not answered (exit 1); 0 = wait for ever. run_rig.sh sets 30
                               # for a controller of one's own (above a controller frozen 7 s
                               # or restarted in several s); not for ours: the loop also
                               # waits while a starved observer holds a writer's history back,
                               # and a long wait then is slow, not wrong (seen: > 30 s with
                               # four busy processes on 2 cores)
    report_path: ""            # write what was sent and received per topic and, realtime, the
                               # timing statistics (JSON) here, for the run's check
    diagnostics_period_s: 1.0  # wall s between /diagnostics messages
    reader_check_period_s: 0.05  # lockstep, while waiting: how often to look for a new reader
