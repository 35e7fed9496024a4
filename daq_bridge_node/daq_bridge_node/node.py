"""daq_bridge_node: the rig's hardware behind the simulator's topics. Stands in for
rig_sim_node and actuator_node; the controller and everything downstream see the
same contract (rig_ros.contract).

Each sample it reads the DAQ and publishes /rig/encoders and /rig/bit_load, writes
each /rig/torque_command to the converter through the safety guard (non-finite
refused, limits clamped, watchdog), and publishes /rig/motor_torque (the converter's
torque estimate where one is wired, else the value written). /diagnostics carries
its state.

lockstep (model backend only): like rig_sim_node it owns time, publishes /clock and
waits for each sample's command. realtime: the hardware's sample clock paces the
loop; a command is written when it arrives, and the motor torque stamped t_k is
published once the interval [t_k, t_k + h] is over.

`daq_bridge_node --dry-run [--daq-config FILE] [--params FILE]` opens the channels,
prints one scaled sample and writes nothing (no ROS needed).
"""

import json
import sys
import time

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from rig_core.boundary import user_boundary
from rig_core.params import ParameterError
from rig_ros import contract, parameters
from rig_ros.diagnostics import Diagnostics
from rig_ros.inbox import Inbox
from rig_ros.node_main import main as node_main
from rig_ros.diagnostics import Rejections
from rig_ros.node_main import (ReaderWatch, expected_writers, settle, wait_for_all_readers,
                                wait_for_writers)

from . import config as daq_config
from .backends import DaqError, make_backend
from .dry_run import dry_run
from .guard import CommandGuard

PACKAGE = "daq_bridge_node"


class DaqBridgeNode(Node):
    def __init__(self):
        super().__init__(PACKAGE)
        self.params, self.settings = parameters.declare(self, PACKAGE)
        self.daq = daq_config.load(self.settings["daq_config"] or None)
        self.lockstep = self.settings["time_mode"] == "lockstep"
        if self.lockstep and self.daq.backend != "model":
            raise ParameterError(f"time_mode = lockstep: the {self.daq.backend} backend is real "
                                 "hardware, which cannot wait for the controller; use realtime")
        self.backend = make_backend(self.daq, self.params, realtime=not self.lockstep)
        self.guard = CommandGuard(self.daq.safety)
        self.h_s = self.params.run.sample_period_s
        self.h_ns = contract.sample_period_ns(self.h_s)
        qos = contract.rig_qos()
        self.inbox = Inbox(self, expected_writers(self.settings["expected_writers"],
                                                  self.get_namespace()))
        self.rejections = Rejections(self)
        self.start_ns = None  # realtime: the first sample's stamp
        self.encoders_pub = self.inbox.publisher(JointState, contract.ENCODERS, qos)
        self.bit_load_pub = self.inbox.publisher(WrenchStamped, contract.BIT_LOAD, qos)
        self.motor_pub = self.inbox.publisher(WrenchStamped, contract.MOTOR_TORQUE, qos)
        self.clock_pub = self.inbox.publisher(Clock, contract.CLOCK, qos) if self.lockstep else None
        self.diagnostics = Diagnostics(self, self.inbox, self.status,
                                       self.settings["diagnostics_period_s"],
                                       hardware_id=self.backend.name)
        self.command_sub = self.inbox.subscribe(WrenchStamped, contract.TORQUE_COMMAND,
                                                self.on_command, qos)
        self.commands = {}           # lockstep: stamp (ns) -> command (N m)
        self.newest_command = -1     # realtime: newest stamp written (ns)
        self.sample_stamp = 0        # stamp of the sample in progress (ns)
        self.samples = self.late_commands = 0

    # -- commands ------------------------------------------------------------------
    def on_command(self, msg):
        stamp = contract.from_stamp(msg.header.stamp)
        if self.lockstep:
            problem = contract.lockstep_stamp_problem(
                stamp, self.h_ns, (self.params.n_samples - 1) * self.h_ns, "a command")
        else:
            problem = contract.realtime_stamp_problem(stamp, self.start_ns, self.h_ns,
                                                      self.get_clock().now().nanoseconds)
        if problem:
            self.rejections(contract.TORQUE_COMMAND, problem, "ignored")
            return
        if self.lockstep:
            self.commands[stamp] = msg.wrench.torque.z
        elif stamp > self.newest_command:  # realtime: the newest command wins
            self.late_commands += stamp < self.sample_stamp
            self.newest_command = stamp
            self.write(msg.wrench.torque.z)

    def write(self, command_nm):
        """The command through the guard to the converter (a refused one writes nothing:
        the converter holds its input)."""
        torque_nm, problem = self.guard.admit(command_nm)
        logger = self.get_logger()
        if torque_nm is None:
            logger.error(f"{problem}; the converter holds its input",
                         throttle_duration_sec=1.0)
            return
        if problem:
            logger.warning(f"{problem} ({self.guard.clamped} so far)", throttle_duration_sec=5.0)
        if self.guard.released_now:
            logger.info("torque commands are back: watchdog released")
            self.diagnostics.publish()
        self.backend.write(torque_nm)

    def end_of_sample(self):
        if self.guard.end_of_sample():
            safe = self.daq.safety.safe_torque_nm
            self.backend.write(safe)
            self.get_logger().error(
                f"no torque command for {self.guard.silent_samples} samples: watchdog wrote the "
                f"safe torque {safe} N m (trip {self.guard.trips})")
            self.diagnostics.publish()

    # -- samples -------------------------------------------------------------------
    def publish_sample(self, stamp_ns, sample):
        # (/clock and /rig/bit_load only when they have a reader: a recorder, a viewer)
        if self.clock_pub is not None and self.clock_pub.has_readers():
            self.clock_pub.publish(Clock(clock=contract.to_stamp(stamp_ns)))
        self.encoders_pub.publish(contract.encoders_msg(
            stamp_ns, sample.theta_t, sample.theta_b, sample.omega_t, sample.omega_b))
        if self.bit_load_pub.has_readers():
            self.bit_load_pub.publish(contract.wrench_msg(stamp_ns, sample.torque_on_bit_nm,
                                                          sample.weight_on_bit_n))
        self.samples += 1

    def publish_motor_torque(self, stamp_ns):
        self.motor_pub.publish(contract.wrench_msg(stamp_ns, self.backend.applied_torque_nm()))

    def status(self):
        """/diagnostics: error while the watchdog holds the safe torque, warning once
        commands were clamped or refused or samples were late."""
        state = self.state()
        if state["watchdog_tripped"]:
            return "error", "watchdog: no torque command, safe torque written", state
        if state["refused_commands"] or state["clamped_commands"] or state["late_hardware_samples"]:
            return "warn", "commands refused or clamped, or samples late (see values)", state
        return "ok", "running", state

    def state(self):
        return {"backend": self.backend.name, "time_mode": self.settings["time_mode"],
                "samples": self.samples, "watchdog_tripped": self.guard.tripped,
                "watchdog_trips": self.guard.trips, "clamped_commands": self.guard.clamped,
                "refused_commands": self.guard.refused, "late_commands": self.late_commands,
                "late_hardware_samples": getattr(self.backend, "late_samples", 0),
                "motor_torque_nm": self.backend.applied_torque_nm()}

    # -- runs ----------------------------------------------------------------------
    def run(self):
        publishers = [p for p in (self.encoders_pub, self.bit_load_pub, self.motor_pub,
                                  self.clock_pub) if p is not None]
        if not (wait_for_all_readers(self, publishers, self.settings["expected_readers"], "daq")
                and wait_for_writers(self, self.command_sub, 1)):
            return 0
        self.get_logger().info(f"backend {self.backend.describe()}; config {self.daq.source}")
        try:
            self.backend.open()
            if self.lockstep:
                return self.run_lockstep()
            settle(self, self.settings["observer_settle_s"])
            return self.run_realtime()
        except DaqError as exc:
            self.get_logger().error(f"{exc}; stopping")
            return 1
        finally:
            try:
                self.backend.close(write_safe=True)  # the safe torque, then the tasks close
            except DaqError as exc:
                self.get_logger().error(f"writing the safe torque at shutdown: {exc}")
            self.diagnostics.publish()
            self.get_logger().info("run done: " + json.dumps(self.state()))

    def run_lockstep(self):
        n = self.params.n_samples
        self.get_logger().info(f"lockstep run: {n} samples at h = {self.h_s} s")
        new_readers = ReaderWatch(self, self.encoders_pub)
        for k in range(n):
            self.sample_stamp = stamp = k * self.h_ns
            sample = self.backend.read()
            self.publish_sample(stamp, sample)

            def ready(stamp=stamp, sample=sample):
                if new_readers.appeared():  # a restarted controller: the sample to answer
                    self.get_logger().warning(f"a new reader of {contract.ENCODERS}: publishing "
                                              f"the sample at {stamp / 1e9:.6f} s again")
                    self.publish_sample(stamp, sample)
                return stamp in self.commands

            def say(k=k, stamp=stamp):
                self.get_logger().warning(
                    f"waiting for {contract.TORQUE_COMMAND} stamped {stamp / 1e9:.6f} s (sample "
                    f"{k}) for over {self.settings['patience_s']} s: is smc_controller_node "
                    "running?")
            if not self.inbox.spin_until(ready, patience_s=self.settings["patience_s"],
                                         on_impatience=say):
                return 0
            self.write(self.commands.pop(stamp))
            self.publish_motor_torque(stamp)
            self.diagnostics.tick()
        self.get_logger().info(f"lockstep run done: {n} samples")
        return 0

    def run_realtime(self):
        n = self.params.n_samples
        self.get_logger().info(f"realtime run: {n} samples at h = {self.h_s} s")
        self.start_ns = start_ns = self.get_clock().now().nanoseconds
        start_s = time.monotonic()
        for k in range(n):
            if k:  # the interval of the previous sample is over: its torque is known
                self.publish_motor_torque(self.sample_stamp)
            sample = self.backend.read()  # blocks until the sample clock's k-th tick
            self.sample_stamp = start_ns + k * self.h_ns
            self.publish_sample(self.sample_stamp, sample)
            deadline = start_s + (k + 1) * self.h_s
            if not self.inbox.spin_until(lambda: time.monotonic() >= deadline, deadline=deadline):
                break
            self.end_of_sample()
            self.diagnostics.tick()
        self.publish_motor_torque(self.sample_stamp)
        return 0

    def report(self):
        """What run_rig.sh's check reads (with the inbox's counts), and its counters."""
        return {**self.state(), "samples_expected": self.params.n_samples,
                "rejected_values": dict(self.rejections.counts)}


@user_boundary(PACKAGE)  # (the dry run too; node_main has its own)
def main(args=None):
    argv = sys.argv[1:]
    if "--dry-run" in argv:
        return dry_run(argv)
    return node_main(DaqBridgeNode, PACKAGE)


if __name__ == "__main__":
    raise SystemExit(main())
