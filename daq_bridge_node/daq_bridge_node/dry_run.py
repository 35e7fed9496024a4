"""`daq_bridge_node --dry-run`: open the configured channels, read, print one scaled
sample beside its raw counts and volts, and the command scaling, writing nothing.
The check to make before the first run on the rig: what the node's configure
transition opens, without a ROS graph, never activated."""

import argparse
import sys

from rig_core import params as rig_params
from rig_core.params import ParameterError

from . import config as daq_config
from .backends import DaqError, make_backend

# Two samples, so that the velocity (a backward difference) is a real one.
SAMPLES = 2


def parse(argv):
    parser = argparse.ArgumentParser(
        prog="daq_bridge_node --dry-run",
        description="Open the DAQ channels, print one scaled sample, write nothing.")
    parser.add_argument("--dry-run", action="store_true", required=True)
    parser.add_argument("--daq-config", metavar="FILE",
                        help="hardware configuration (default: the package's config/daq.yaml)")
    parser.add_argument("--params", metavar="FILE", action="append", default=[],
                        help="rig parameters (nested YAML or a ROS 2 params file), for the "
                             "sample period and the model backend")
    # (a ROS invocation may append --ros-args ...: not ours)
    ours = argv[:argv.index("--ros-args")] if "--ros-args" in argv else argv
    return parser.parse_args(ours)


def dry_run(argv, out=sys.stdout):
    args = parse(argv)
    try:
        config = daq_config.load(args.daq_config)
        params = rig_params.load(files=args.params)
    except ParameterError as exc:
        print(f"daq_bridge_node: error: {exc}", file=sys.stderr)
        return 2
    # the backend the node's configure opens, without its safe-torque write
    backend = make_backend(config, params, realtime=False)
    print(f"dry run: {backend.describe()}; config {config.source}; "
          f"h = {params.run.sample_period_s} s; nothing is written", file=out)
    try:
        backend.open(write_safe=False)
        for _ in range(SAMPLES):
            sample = backend.read()
    except DaqError as exc:
        print(f"daq_bridge_node: error: {exc}", file=sys.stderr)
        backend.close(write_safe=False)
        return 1
    backend.close(write_safe=False)
    raw = getattr(backend, "last_raw", {})
    for name, value in raw.items():
        print(f"  raw    {name:24s} {value:14.6g}", file=out)
    rows = [("theta_t", sample.theta_t, "rad"), ("theta_b", sample.theta_b, "rad"),
            ("omega_t", sample.omega_t, "rad/s"), ("omega_b", sample.omega_b, "rad/s"),
            ("weight_on_bit", sample.weight_on_bit_n, "N"),
            ("torque_on_bit", sample.torque_on_bit_nm, "N m")]
    if sample.torque_estimate_nm is not None:
        rows.append(("torque_estimate", sample.torque_estimate_nm, "N m"))
    for name, value, unit in rows:
        print(f"  scaled {name:24s} {value:14.6g} {unit}", file=out)
    command, safety = config.command, config.safety
    for name in ("safe_torque_nm", "min_torque_nm", "max_torque_nm"):
        torque = getattr(safety, name)
        print(f"  command {name:23s} {torque:10.4g} N m = {command.percent(torque):7.2f} % = "
              f"{command.volts(torque):7.3f} V on {command.channel} (not written)", file=out)
    return 0
