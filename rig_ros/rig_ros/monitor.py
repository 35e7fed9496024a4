"""rig_monitor: collects /rig/encoders, /rig/torque_command and /rig/motor_torque
during a run and computes the run's metrics from them (the keys of
``rigctl simulate --json``), so that a graph run is judged by what went over the
topics. Optionally writes every sample as CSV.

Lockstep, it ends with every sample, command and torque, or, once the last sample is
in, after lockstep_grace_s without a message: what a node killed mid-run had sent and
not yet delivered (DDS keeps it in the writer only) never comes, and is reported as
missing instead of stalling the run.
"""

import json
import math
import sys
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState

from rig_core import scenarios
from rig_core.metrics import json_safe
from rig_core.simulate import scenario_metrics
from rig_ros import contract, parameters
from rig_ros.diagnostics import Diagnostics
from rig_ros.inbox import Inbox
from rig_ros.node_main import main as node_main

PACKAGE = "rig_ros"
COLUMNS = ("time_s", "theta_t_rad", "theta_b_rad", "omega_t_rad_s", "omega_b_rad_s",
           "command_torque_nm", "motor_torque_nm")


class RigMonitor(Node):
    def __init__(self):
        super().__init__("rig_monitor")
        self.params, self.settings = parameters.declare(self, PACKAGE)
        self.scenario = scenarios.get(self.settings["scenario"])
        qos = contract.rig_qos()
        self.h_ns = contract.sample_period_ns(self.params.run.sample_period_s)
        self.n = self.params.n_samples
        self.samples = np.full((self.n, len(COLUMNS)), np.nan)
        self.first_stamp = 0 if self.settings["time_mode"] == "lockstep" else None
        self.counts = {"encoders": 0, "commands": 0, "motor": 0, "outside": 0, "rejected": 0}
        self.inbox = Inbox(self)
        self.diagnostics = Diagnostics(self, self.inbox, self.status,
                                       self.settings["diagnostics_period_s"])
        self.inbox.subscribe(JointState, contract.ENCODERS, self.on_encoders, qos)
        self.inbox.subscribe(WrenchStamped, contract.TORQUE_COMMAND, self.on_command, qos)
        self.inbox.subscribe(WrenchStamped, contract.MOTOR_TORQUE, self.on_motor, qos)
        self.started = self.last = None
        self.last_message_s = time.monotonic()  # of any topic

    def row(self, stamp_ns):
        if self.first_stamp is None:
            self.first_stamp = stamp_ns
        k = round((stamp_ns - self.first_stamp) / self.h_ns)
        if 0 <= k < self.n:
            return k
        self.counts["outside"] += 1  # e.g. torques for after the run, from the delay line
        return None

    # A sample, command or torque that comes again (after a node restart) overwrites
    # its row and is counted once; bad input is left out and counted.
    def on_encoders(self, msg):
        self.last_message_s = time.monotonic()
        if contract.encoders_problem(msg, self.params.limits):
            self.counts["rejected"] += 1
            return
        stamp, theta_t, theta_b, omega_t, omega_b = contract.read_encoders(msg)
        k = self.row(stamp)
        self.started = self.started or time.monotonic()
        self.last = time.monotonic()
        if k is not None:
            self.counts["encoders"] += int(np.isnan(self.samples[k, 0]))
            self.samples[k, :5] = ((stamp - self.first_stamp) / 1e9, theta_t, theta_b, omega_t,
                                   omega_b)

    def on_torque(self, msg, column, kind):
        self.last_message_s = time.monotonic()
        if contract.torque_problem(msg, self.params.limits):
            self.counts["rejected"] += 1
            return
        k = self.row(contract.from_stamp(msg.header.stamp))
        if k is not None:
            self.counts[kind] += int(np.isnan(self.samples[k, column]))
            self.samples[k, column] = msg.wrench.torque.z

    def on_command(self, msg):
        self.on_torque(msg, 5, "commands")

    def on_motor(self, msg):
        self.on_torque(msg, 6, "motor")

    def status(self):
        values = {"samples_expected": self.n, **{f"{k}_received": v for k, v in self.counts.items()}}
        return ("warn" if self.counts["rejected"] else "ok"), "monitoring", values

    def complete(self):
        self.diagnostics.tick()
        return min(self.counts["encoders"], self.counts["commands"], self.counts["motor"]) >= self.n

    def run(self):
        if self.settings["time_mode"] == "lockstep":
            last_sample = self.n - 1
            self.inbox.spin_until(lambda: self.complete() or (
                not np.isnan(self.samples[last_sample, 0])
                and time.monotonic() - self.last_message_s > self.settings["lockstep_grace_s"]))
        else:  # until shut down, every sample and torque, or a grace period of silence
            grace_s = self.settings["grace_s"] + self.params.actuator.delay_s
            self.inbox.spin_until(lambda: self.complete() or (
                self.last is not None and time.monotonic() - self.last > grace_s))
        self.finish()
        return 0

    def finish(self):
        have = ~np.isnan(self.samples[:, 0])
        rows = self.samples[have]
        if not len(rows):
            self.get_logger().error("no samples received")
            return
        # (realtime: the torques of the last converter delay never come, by design)
        missing = {name: int(np.isnan(rows[:, column]).sum())
                   for name, column in (("commands", 5), ("motor torques", 6))}
        if self.settings["time_mode"] == "lockstep" and any(missing.values()):
            self.get_logger().warning(
                "missing after the last sample: " + ", ".join(f"{count} {name}" for name, count
                                                              in missing.items())
                + " (sent by a node killed mid-run and not delivered before it died?)")
        torque = rows[:, 6].copy()
        # A sample whose applied torque never came (end of a realtime run): hold the last.
        for i in range(len(torque)):
            if math.isnan(torque[i]):
                torque[i] = torque[i - 1] if i else self.params.controller.open_loop_torque_nm
        wall_s = (self.last - self.started) if self.started else 0.0
        result = scenario_metrics(self.scenario, self.params, rows[:, 0], rows[:, 4], torque, wall_s)
        result.update({"time_mode": self.settings["time_mode"], "samples_expected": self.n,
                       "samples_received": int(have.sum()),
                       "commands_received": self.counts["commands"],
                       "motor_torques_received": self.counts["motor"],
                       "rejected_by_monitor": self.counts["rejected"]})
        text = json.dumps(json_safe(result))
        print(text, flush=True)
        if self.settings["metrics_path"]:
            with open(self.settings["metrics_path"], "w") as f:
                f.write(text + "\n")
        if self.settings["samples_path"]:
            np.savetxt(self.settings["samples_path"], rows, delimiter=",",
                       header=",".join(COLUMNS), comments="", fmt="%.17g")


def main(args=None):
    return node_main(RigMonitor, "rig_monitor")


if __name__ == "__main__":
    sys.exit(main())
