#!/usr/bin/env python3
"""Speed of the node graph, through scripts/run_rig.sh (every node with `ros2 run`).

- lockstep real-time factor of fig8a (60 s simulated) at h = 10 ms and h = 1 ms:
  simulated time over the wall time from the first sample to the last, as the run
  monitor measures it (start-up excluded);
- realtime latency at 100 Hz and 1 kHz (fig3, 10 s of wall time): from a sample's
  instant to the arrival at the simulator of the torque derived from it, less the
  converter's intended delay (0.4 s on the rig); percentiles over every sample. The
  same with no converter delay (the bare sim -> controller -> converter -> sim chain)
  is printed too.

    python bench/graph.py [--json]        (after `source scripts/env.sh`)
Targets on the 2-core machine: rtf_10ms >= 10, realtime_p99_ms_100hz <= 2.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

RUN_RIG = Path(__file__).resolve().parents[1] / "scripts" / "run_rig.sh"
FAST = ["--set", "run.sample_period_s=0.001", "--set", "run.max_step_s=0.001"]


def run_rig(*args):
    with tempfile.TemporaryDirectory() as out:
        env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
               "ROS_DOMAIN_ID": str(1 + os.getpid() % 100)}
        result = subprocess.run([str(RUN_RIG), *args, "--json", "--out", out, "--timeout", "600"],
                                capture_output=True, text=True, env=env)
        if result.returncode != 0:
            sys.exit(f"run_rig.sh {' '.join(args)} failed:\n{result.stderr}")
        return json.loads(result.stdout)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    log = (lambda *a: print(*a, file=sys.stderr)) if args.json else print

    result = {}
    for key, extra in (("rtf_10ms", []), ("rtf_1ms", FAST)):
        m = run_rig("--scenario", "fig8a", *extra)
        assert m["samples_received"] == m["samples_expected"]
        result[key] = m["real_time_factor"]
        log(f"lockstep fig8a, 60 s at h = {m['sample_period_s'] * 1e3:g} ms: "
            f"{m['samples_expected']} samples in {m['wall_s']:.2f} s, RTF {m['real_time_factor']:.1f}")
    for key, extra in (("100hz", []), ("1khz", FAST),
                       ("chain_100hz", ["--set", "actuator.delay_s=0"])):
        m = run_rig("--scenario", "fig3", "--duration", "10", "--realtime", *extra)
        result[f"realtime_p50_ms_{key}"] = m["latency_p50_ms"]
        result[f"realtime_p99_ms_{key}"] = m["latency_p99_ms"]
        result[f"realtime_late_{key}"] = m["late_torques"] + m["late_ticks"]
        log(f"realtime fig3 at {m['rate_hz']:g} Hz, converter delay {m['converter_delay_s']:g} s: "
            f"latency p50 {m['latency_p50_ms']:.3f} ms, p99 {m['latency_p99_ms']:.3f} ms, "
            f"max {m['latency_max_ms']:.3f} ms; late ticks {m['late_ticks']}, late torques "
            f"{m['late_torques']} of {m['samples']}")
    if args.json:
        print(json.dumps(result))


if __name__ == "__main__":
    main()
