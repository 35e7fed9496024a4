"""Load: a 60 s realtime run at 1 kHz, recorded, loses no sample: every topic's
stamps in the bag run without a gap, and the monitor saw every sample."""

import struct

import numpy as np

from graph_helpers import run_rig
from rig_core.bag import iter_raw

H_NS = 1_000_000          # 1 kHz
DURATION_S = 60
SAMPLES = DURATION_S * 1000 + 1
STAMP = struct.Struct("<iI")  # header.stamp, after the 4-byte CDR encapsulation


def stamps_by_topic(bag):
    stamps = {}
    for message in iter_raw(bag):
        if message.topic.startswith("/rig/"):
            sec, nanosec = STAMP.unpack_from(message.data, 4)
            stamps.setdefault(message.topic, []).append(sec * 1_000_000_000 + nanosec)
    return {topic: np.array(values, dtype=np.int64) for topic, values in stamps.items()}


def test_a_60_s_realtime_run_at_1_khz_with_recording_loses_no_sample(tmp_path, ros_env):
    bag = tmp_path / "khz_bag"
    run = run_rig(tmp_path, ros_env, "--scenario", "fig3", "--realtime", "--duration",
                  DURATION_S, "--set", f"run.sample_period_s={H_NS / 1e9}", "--set", f"run.max_step_s={H_NS / 1e9}",
                  "--bag", bag,
                  timeout=240)
    m = run.metrics
    print(f"\n1 kHz realtime, recorded: late ticks {m['late_ticks']}, late torques "
          f"{m['late_torques']}, latency p99 {m['latency_p99_ms']:.3f} ms")
    assert m["samples_received"] == m["samples_expected"] == SAMPLES
    assert m["late_ticks"] <= SAMPLES // 20  # (the realtime test's 5 %: host stalls)
    stamps = stamps_by_topic(bag)
    samples = stamps["/rig/encoders"]
    assert len(samples) == SAMPLES and np.all(np.diff(samples) == H_NS)  # every sample
    assert np.array_equal(stamps["/rig/bit_load"], samples)
    for topic in ("/rig/torque_command", "/rig/controller_state"):
        # a command for every sample (after the last one the controller's stale-input
        # fallback adds open-loop commands, stamped off the grid, until it is stopped)
        answered = np.isin(stamps[topic], samples)
        assert np.array_equal(np.unique(stamps[topic][answered]), samples), topic
    # the converter releases each command tau later: every one of them, without a gap
    motor = np.sort(stamps["/rig/motor_torque"])
    released = motor[np.isin(motor, samples + 400 * H_NS)]
    assert np.array_equal(released, samples[:len(released)] + 400 * H_NS)
    assert released[-1] >= samples[-1]  # up to the end of the run at least
