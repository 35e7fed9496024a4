"""rig_sim_node: the two-disk rig. Publishes /rig/encoders and /rig/bit_load each
sample, as the instruments read them (exact, or counts and load-cell noise with
sensors.model = daq: rig_core.model.sensors), and applies /rig/motor_torque.

lockstep: publishes /clock and the sample at t_k, waits for the motor torque
stamped t_k, integrates to t_k + h. realtime: steps on a wall-clock timer; the
interval [t_k, t_k + h] gets the torque stamped t_k if it has arrived, else the
latest one (a late sample).

A non-finite or implausible torque is rejected (counted, logged, on /diagnostics).
In lockstep, when a new reader of /rig/encoders appears while we wait (a restarted
controller), the samples whose torques have not come yet are published again, so
that the run resumes where it paused. A sample whose answer has not come after
answer_timeout_s of wall time ends the run with an error naming it (exit 1).
"""

import collections
import json
import time

import numpy as np
from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from rig_core._jit import direct
from rig_core.model.plant import plant_step, rest_state, torque_on_bit
from rig_core.model.sensors import Instruments
from rig_ros import contract, parameters
from rig_ros.diagnostics import Diagnostics, Rejections
from rig_ros.inbox import Inbox
from rig_ros.node_main import main as node_main
from rig_ros.node_main import (ReaderWatch, expected_writers, settle, wait_for_all_readers,
                                wait_for_writers)

PACKAGE = "rig_sim_node"


class RigSimNode(Node):
    def __init__(self):
        super().__init__(PACKAGE)
        self.params, self.settings = parameters.declare(self, PACKAGE)
        qos = contract.rig_qos()
        self.writers = expected_writers(self.settings["expected_writers"], self.get_namespace())
        self.inbox = Inbox(self, self.writers)
        self.lockstep = self.settings["time_mode"] == "lockstep"
        self.h_s = self.params.run.sample_period_s
        self.h_ns = contract.sample_period_ns(self.h_s)
        self.plant, self.bit = self.params.plant_model(), self.params.bit_model()
        self.substeps = self.params.substeps
        self.delay_samples = self.params.converter_model().delay_samples
        self.state = rest_state()
        # the compiled kernels, loaded now (not at the first sample), called without
        # numba's dispatch (rig_core._jit.direct)
        self.plant_step = direct(plant_step, self.state, 0.0, self.h_s, self.substeps,
                                 self.plant, self.bit)
        self.torque_on_bit = direct(torque_on_bit, self.state, self.plant, self.bit)
        self.instruments = Instruments(self.params)
        self.encoders_pub = self.inbox.publisher(JointState, contract.ENCODERS, qos)
        self.bit_load_pub = self.inbox.publisher(WrenchStamped, contract.BIT_LOAD, qos)
        self.clock_pub = self.inbox.publisher(Clock, contract.CLOCK, qos)
        # (the loop's topics go serialized: see contract, "serialized messages")
        self.torque_sub = self.inbox.subscribe(WrenchStamped, contract.MOTOR_TORQUE,
                                               self.on_motor_torque, qos, raw=True)
        self.torques = {}   # stamp (ns) -> applied torque (N m)
        self.newest_torque = -1  # newest stamp (ns) received: the converter's progress
        self.arrivals = []  # realtime: (stamp ns, arrival ns)
        self.rejections = Rejections(self)
        self.diagnostics = Diagnostics(self, self.inbox, self.status,
                                       self.settings["diagnostics_period_s"])
        # lockstep: the samples published lately, to publish again to a new reader
        self.recent = collections.deque(maxlen=self.settings["max_lead_samples"] + 2)
        self.stamp = 0            # the sample in progress (ns)
        self.waiting = False
        self.republished = 0
        self.last_torque_stamp = contract.last_torque_stamp_ns(self.params, self.h_ns)
        self.start_ns = None     # realtime: the first sample's stamp
        self.samples_run = 0     # samples published (each once)
        self.stats = {}          # realtime: timing statistics
        self.failure = None      # why the run ended early (for the run's check), or None

    def status(self):
        waiting = f"waiting for {contract.MOTOR_TORQUE} stamped {self.stamp / 1e9:.6f} s"
        values = {"time_mode": self.settings["time_mode"], "sample_stamp_s": self.stamp / 1e9,
                  "samples_republished": self.republished, **self.rejections.values()}
        if self.waiting:
            return "warn", waiting, values
        return ("warn" if self.rejections.total else "ok"), "running", values

    def on_motor_torque(self, data):
        stamp, torque, _ = contract.wrench_from_cdr(data)
        problem = contract.torque_value_problem(torque, self.params.limits)
        if problem:
            self.rejections(contract.MOTOR_TORQUE, problem, "ignored (the previous torque holds)")
            return
        if self.lockstep:
            if stamp < self.stamp:
                return  # a repeat of a torque already applied (a restarted converter)
            problem = contract.lockstep_stamp_problem(stamp, self.h_ns, self.last_torque_stamp)
        else:
            problem = contract.realtime_stamp_problem(stamp, self.start_ns, self.h_ns,
                                                      self.get_clock().now().nanoseconds)
        if problem:
            self.rejections(contract.MOTOR_TORQUE, problem, "ignored")
            return
        self.torques[stamp] = torque
        if stamp > self.newest_torque:
            self.newest_torque = stamp
        if not self.lockstep:
            self.arrivals.append((stamp, time.time_ns()))

    def publish_sample(self, stamp_ns):
        """The sample at stamp_ns on /rig/encoders, and on /rig/bit_load and /clock
        (lockstep) if they have a reader."""
        bit_load = self.bit_load_pub.has_readers()
        *encoders, weight_n, torque_nm = self.instruments.read(
            self.state, self.torque_on_bit(self.state, self.plant, self.bit) if bit_load else 0.0,
            self.params.bit.W_b)
        messages = (contract.encoders_cdr(stamp_ns, *encoders),
                    contract.wrench_cdr(stamp_ns, torque_nm, weight_n) if bit_load else None)
        if self.lockstep:
            if self.clock_pub.has_readers():
                self.clock_pub.publish(Clock(clock=contract.to_stamp(stamp_ns)))
            self.recent.append((stamp_ns, messages))
        self.encoders_pub.publish(messages[0])
        if bit_load:
            self.bit_load_pub.publish(messages[1])
        self.samples_run += 1

    def check_readers(self):
        """Lockstep, while waiting (only then: a restarted controller means a wait): a
        new reader of our samples gets again every sample whose torque has not come yet."""
        if self.new_readers.appeared() and self.recent:
            delay_ns = self.delay_samples * self.h_ns
            again = [(s, m) for s, m in self.recent if s > self.newest_torque - delay_ns] \
                or [self.recent[-1]]
            self.get_logger().warning(
                f"a new reader of {contract.ENCODERS}: publishing again the {len(again)} "
                f"sample(s) from {again[0][0] / 1e9:.6f} s whose torques have not come")
            for _, (encoders, bit_load) in again:
                self.encoders_pub.publish(encoders)
                if bit_load is not None:
                    self.bit_load_pub.publish(bit_load)
            self.republished += len(again)
        self.diagnostics.tick()

    def step(self, torque_nm):
        self.state = self.plant_step(self.state, float(torque_nm), self.h_s, self.substeps,
                                     self.plant, self.bit)

    def run(self):
        # The controller reads samples only once the converter and the monitor read its
        # commands, and the converter reads commands only once we read its torque: the
        # readers of our samples mean that the whole chain is connected.
        publishers = [self.encoders_pub, self.bit_load_pub]
        if self.settings["time_mode"] == "lockstep":
            publishers.append(self.clock_pub)
        if not (wait_for_all_readers(self, publishers, self.settings["expected_readers"])
                and wait_for_writers(self, self.torque_sub, 1)):
            return 0
        self.new_readers = ReaderWatch(self, self.encoders_pub,
                                       self.settings["reader_check_period_s"])
        if self.settings["time_mode"] == "lockstep":
            return self.run_lockstep()
        settle(self, self.settings["observer_settle_s"])
        return self.run_realtime()

    def run_lockstep(self):
        n = self.params.n_samples
        self.get_logger().info(f"lockstep run: {n} samples at h = {self.h_s} s")
        # The converter's delay lets us run ahead of the controller, but a long lead
        # puts hundreds of messages in flight, and a burst the middleware drops stalls
        # the loop until its reliable repair: keep the lead to max_lead_samples. The
        # torque stamped t + tau means that the command for t has been made: with N =
        # max_lead_samples we step past sample k only once the torque stamped
        # (k - N) h + tau is in, i.e. once the command for sample k - N has come, so at
        # most N + 1 samples (k - N + 1 .. k + 1) are ever out unanswered. lead_ns is
        # negative when N < delay_samples (a lead shorter than the converter's delay:
        # a controller's keep-last reader); the bound reads the same. It holds to the
        # end: the last samples wait for their lead's commands too, whose torques are
        # stamped beyond the run's last sample (before, they went out in one burst, the
        # converter's delay ahead of the commands, and overflowed such a reader).
        lead_ns = (self.settings["max_lead_samples"]
                   - self.delay_samples) * self.h_ns
        torques, drain, tick = self.torques, self.inbox.drain, self.diagnostics.tick
        for k in range(n):
            self.stamp = stamp = k * self.h_ns
            self.publish_sample(stamp)
            drain()
            # (usually the torque is in: the converter runs a delay ahead of the sample)
            if not (stamp in torques and self.newest_torque >= stamp - lead_ns):
                if not self.wait_for_torque(k, stamp, lead_ns):
                    return 1 if self.failure else 0
            torque = torques.pop(stamp)
            if k + 1 < n:
                self.step(torque)
            if not k & 15:  # (/diagnostics once a second: a look every 16 samples does)
                tick()
        self.get_logger().info(f"lockstep run done: {n} samples, {self.params.run.duration_s} s")
        return 0

    def wait_for_torque(self, k, stamp, lead_ns):
        """Receive until the torque stamped ``stamp`` (sample k) is in and the lead bound
        holds, looking for a new reader of our samples meanwhile (check_readers); says
        so after patience_s. False if the node is stopped first."""
        timeout_s = self.settings["answer_timeout_s"]
        give_up_s = time.monotonic() + timeout_s if timeout_s > 0 else float("inf")
        timed_out = []

        def ready():
            self.check_readers()
            if stamp in self.torques and self.newest_torque >= stamp - lead_ns:
                return True
            if time.monotonic() > give_up_s:
                timed_out.append(True)
                return True
            return False

        def say():
            self.get_logger().warning(
                f"waiting for {contract.MOTOR_TORQUE} stamped {stamp / 1e9:.6f} s (sample {k}) "
                f"for over {self.settings['patience_s']} s: are {self.converter_name()} and "
                f"{self.controller_name()} running?")
            self.waiting = True
            self.diagnostics.publish()
        if not self.inbox.spin_until(ready, patience_s=self.settings["patience_s"],
                                     on_impatience=say):
            return False
        if timed_out:
            self.failure = self.unanswered(k, stamp, lead_ns, timeout_s)
            self.get_logger().error(self.failure)
            return False
        if self.waiting:
            self.waiting = False
            self.get_logger().info(f"{contract.MOTOR_TORQUE} stamped {stamp / 1e9:.6f} s "
                                   "came: running again")
            self.diagnostics.publish()
        return True

    def controller_name(self):
        return self.writers.get(contract.TORQUE_COMMAND, "/smc_controller_node").lstrip("/")

    def converter_name(self):
        return self.writers.get(contract.MOTOR_TORQUE, "/actuator_node").lstrip("/")

    def unanswered(self, k, stamp, lead_ns, timeout_s):
        """The error that ends a lockstep run whose sample ``k`` has waited timeout_s:
        names the sample whose command is missing (the torque stamped t_k is the
        command of sample k - delay_samples, or the start's hold, which comes with the
        command of sample 0; the lead bound waits for the command after the newest)."""
        if stamp not in self.torques:
            missing = max(0, k - self.delay_samples)
        else:
            missing = self.newest_torque // self.h_ns - self.delay_samples + 1
        what = (f"{contract.MOTOR_TORQUE} stamped {stamp / 1e9:.6f} s" if stamp not in self.torques
                else f"the lead bound (max_lead_samples {self.settings['max_lead_samples']})")
        return (f"no answer to sample {missing} (t = {missing * self.h_ns / 1e9:.6g} s) on "
                f"{contract.TORQUE_COMMAND} within answer_timeout_s = {timeout_s:g} s (waiting at "
                f"sample {k} for {what}): {self.controller_name()} did not answer it, or "
                f"{self.converter_name()} rejected its answer (see its log); the run ends here")

    def run_realtime(self):
        n = self.params.n_samples
        self.get_logger().info(f"realtime run: {n} samples at h = {self.h_s} s")
        self.start_ns = start_ns = self.get_clock().now().nanoseconds
        start = time.monotonic()
        held = self.params.controller.open_loop_torque_nm  # the converter's hold
        hold_ns = round(self.params.actuator.delay_s * 1e9)
        late_ticks = late_torques = 0
        self.publish_sample(start_ns)
        for k in range(1, n):
            deadline = start + k * self.h_s
            if not self.inbox.spin_until(lambda: time.monotonic() >= deadline, deadline=deadline):
                break
            if time.monotonic() - deadline > 0.5 * self.h_s:
                late_ticks += 1
            due = start_ns + (k - 1) * self.h_ns
            if due not in self.torques and due >= start_ns + hold_ns:
                late_torques += 1  # (before hold_ns the converter holds the open-loop torque)
            arrived = [s for s in self.torques if s <= due]
            if arrived:
                held = self.torques[max(arrived)]
                for s in arrived:
                    del self.torques[s]
            self.step(held)
            self.stamp = start_ns + k * self.h_ns
            self.publish_sample(self.stamp)
            self.diagnostics.tick()
        waited_ms = self.take_last_late_torque(start_ns + (n - 2) * self.h_ns)
        self.timing(late_ticks, late_torques, self.samples_run, waited_ms)
        return 0

    def take_last_late_torque(self, due):
        """A torque late for the last step is still the run's: wait for it (at most
        last_torque_grace_s), so that the check counts it late, as any other late torque,
        and not missing (it came 5-50 ms after the end on a loaded host). Returns the
        wall ms it waited."""
        if self.samples_run < self.params.n_samples or due <= self.newest_torque:
            return 0.0
        started = time.monotonic()
        grace_end = started + self.settings["last_torque_grace_s"]
        self.inbox.spin_until(lambda: due <= self.newest_torque or time.monotonic() >= grace_end,
                              deadline=grace_end)
        return (time.monotonic() - started) * 1e3

    def report(self):
        """What run_rig.sh's check reads (with the inbox's counts): the samples run."""
        return {"time_mode": self.settings["time_mode"], "samples_expected": self.params.n_samples,
                "samples_run": self.samples_run,
                "completed": self.samples_run == self.params.n_samples,
                "rejected_values": dict(self.rejections.counts),
                "first_rejected": dict(self.rejections.first), "failure": self.failure,
                **self.stats}

    def timing(self, late_ticks, late_torques, samples, last_torque_wait_ms):
        delay_ns = round(self.params.actuator.delay_s * 1e9)
        latency_ms = np.array([(arrival - stamp) / 1e6 for stamp, arrival in self.arrivals])
        stats = {"samples": samples, "rate_hz": 1.0 / self.h_s, "late_ticks": late_ticks,
                 "late_torques": late_torques, "converter_delay_s": delay_ns / 1e9,
                 "latency_p50_ms": float(np.percentile(latency_ms, 50)) if latency_ms.size else None,
                 "latency_p99_ms": float(np.percentile(latency_ms, 99)) if latency_ms.size else None,
                 "latency_max_ms": float(latency_ms.max()) if latency_ms.size else None,
                 "rejected_torques": self.rejections.total,
                 "last_torque_wait_ms": last_torque_wait_ms}
        self.get_logger().info("realtime run done: " + json.dumps(stats))
        self.stats = stats


def main(args=None):
    return node_main(RigSimNode, PACKAGE)


if __name__ == "__main__":
    raise SystemExit(main())
