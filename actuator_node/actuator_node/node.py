"""actuator_node: the frequency-converter emulator. Turns /rig/torque_command into
/rig/motor_torque: T_t(t) = min(T_max, max(T_min, T_c(t - tau))).

The delay is carried by the stamps: the command stamped s becomes the applied
torque stamped s + tau. In lockstep that torque is published as soon as the
command arrives, which lets the simulator run up to tau ahead of the controller;
in realtime it is published when the ROS clock reaches s + tau. Before the first
command is older than tau the converter holds the open-loop torque.

A non-finite or implausible command is rejected (counted, logged) and the last
valid command takes its place, as a real converter holds its input. A converter
restarted mid-run (lockstep) takes up the commands from where the controller
resends them; the open-loop hold is for the start of a run only. A new reader of
/rig/motor_torque mid-run (a restarted controller whose observer reads it) gets the
recent torques again (lockstep): what the converter applied before it subscribed.

One command per sample: a second command for a sample it has is ignored, counted
as harmless if it is the same (a controller answering a sample that was published
again to a new reader), rejected and named if it differs. A command off the run's
sample instants is rejected naming the sample it was probably meant for; in realtime
one that comes after the sample interval it was for is counted and the first named.
"""

import collections
import heapq
import time

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from rig_core._jit import direct
from rig_core.model.converter import saturate
from rig_ros import contract, parameters
from rig_ros.diagnostics import Diagnostics, Rejections
from rig_ros.inbox import WAIT_SLICE_S, Inbox
from rig_ros.node_main import main as node_main
from rig_ros.node_main import (DISCOVERY_POLL_S, PATIENCE_S, Resender, expected_writers,
                                wait_for_all_readers)

PACKAGE = "actuator_node"
# Commands remembered per stamp, to tell a repeat from a first answer (far more than
# the simulator's lead and the controller's resend window).
REMEMBERED_COMMANDS = 4096


def sample_of(stamp_ns, h_ns, origin_ns=0):
    """The sample a stamp was probably meant for: "sample k (t s)", the nearest one on
    the grid from ``origin_ns`` (lockstep: the run's start; realtime: the first command)."""
    k = round((stamp_ns - origin_ns) / h_ns)
    return f"sample {k} ({k * h_ns / 1e9:.6g} s)"


class ActuatorNode(Node):
    def __init__(self):
        super().__init__(PACKAGE)
        self.params, self.settings = parameters.declare(self, PACKAGE)
        self.qos = qos = contract.rig_qos()
        self.writers = expected_writers(self.settings["expected_writers"], self.get_namespace())
        self.inbox = Inbox(self, self.writers)
        self.model = self.params.converter_model()
        # the kernel, loaded now, called without numba's dispatch (rig_core._jit.direct)
        self.saturate = direct(saturate, 0.0, self.model)
        self.h_ns = contract.sample_period_ns(self.params.run.sample_period_s)
        self.lockstep = self.settings["time_mode"] == "lockstep"
        # lockstep counts whole samples; realtime delays by the ROS clock
        self.delay_ns = (self.model.delay_samples * self.h_ns if self.lockstep
                         else round(self.params.actuator.delay_s * 1e9))
        self.motor_pub = None  # made in run(), once a controller's writer is matched
        # realtime: a heap of (due stamp ns, command N m): the earliest is released first,
        # whatever order they came in
        self.pending = []
        self.first_command_stamp = None  # realtime: the grid's origin
        self.last_command_stamp = (self.params.n_samples - 1) * self.h_ns  # lockstep
        self.resender = None
        self.answered = collections.OrderedDict()  # stamp ns -> the command taken (N m)
        self.repeated = 0      # identical second commands for a sample (harmless)
        self.second = 0        # different second commands for a sample (rejected)
        self.first_second = None
        self.late = 0          # realtime: commands that came after their interval
        self.first_late = None
        self.started = False
        self.last_command = self.params.controller.open_loop_torque_nm
        self.commands = 0
        self.rejections = Rejections(self)
        self.diagnostics = Diagnostics(self, self.inbox, self.status,
                                       self.settings["diagnostics_period_s"])

    def status(self):
        values = {"time_mode": self.settings["time_mode"], "commands": self.commands,
                  "last_command_nm": self.last_command, "pending": len(self.pending),
                  "repeated_commands": self.repeated, "second_commands": self.second,
                  "late_commands": self.late, **self.rejections.values()}
        bad = self.rejections.total or self.second or self.late
        return ("warn" if bad else "ok"), "running", values

    def report(self):
        """What run_rig.sh's check reads (with the inbox's counts)."""
        return {"commands": self.commands, "rejected_values": dict(self.rejections.counts),
                "first_rejected": dict(self.rejections.first), "repeated_commands": self.repeated,
                "second_commands": self.second, "first_second_command": self.first_second,
                "late_commands": self.late, "first_late_command": self.first_late}

    def stamp_problem(self, stamp):
        if self.lockstep:
            problem = contract.lockstep_stamp_problem(stamp, self.h_ns, self.last_command_stamp,
                                                      "a command")
            if problem:
                last = self.last_command_stamp // self.h_ns
                where = (f"probably meant for {sample_of(stamp, self.h_ns)}"
                         if 0 <= stamp <= self.last_command_stamp + self.h_ns // 2
                         else f"not a sample of the run (0 to {last}, "
                              f"{self.last_command_stamp / 1e9:.6g} s)")
                problem += f", {where}"
            return problem
        problem = contract.realtime_stamp_problem(stamp, self.first_command_stamp, self.h_ns,
                                                  self.get_clock().now().nanoseconds)
        if problem and self.first_command_stamp is not None:
            problem += (f", probably meant for {sample_of(stamp, self.h_ns, self.first_command_stamp)}"
                        " after the first command")
        return problem

    def second_command(self, stamp, command):
        """True (and counted) if ``stamp`` has had its command already: the same again
        is harmless, another one is rejected; the first holds either way."""
        first = self.answered.get(stamp)
        if first is None:
            if len(self.answered) < REMEMBERED_COMMANDS or stamp > next(iter(self.answered)):
                return False
            self.repeated += 1  # older than what is remembered: not applied again
            return True
        if first == command or (first != first and command != command):  # (NaN: the same)
            self.repeated += 1
            return True
        origin = 0 if self.lockstep else self.first_command_stamp
        self.second += 1
        if self.first_second is None:
            self.first_second = (f"{sample_of(stamp, self.h_ns, origin)}"
                                 f"{'' if self.lockstep else ' after the first command'}: "
                                 f"{command} N m after {first} N m")
            self.get_logger().error(f"{contract.TORQUE_COMMAND}: rejected a second command for "
                                    f"{self.first_second} (one command per sample; the first "
                                    "holds; counted, only the first is named)")
            self.diagnostics.publish()
        return True

    def apply(self, stamp_ns, command_nm):
        torque = contract.wrench_cdr(stamp_ns, self.saturate(float(command_nm), self.model))
        self.motor_pub.publish(torque)
        if self.lockstep:
            self.resender.messages.append(torque)

    def on_command(self, data):
        stamp, command, _ = contract.wrench_from_cdr(data)
        problem = self.stamp_problem(stamp)
        if problem:  # (no instant to apply it at)
            self.rejections(contract.TORQUE_COMMAND, problem, "ignored")
            return
        if self.first_command_stamp is None:
            self.first_command_stamp = stamp
        if self.second_command(stamp, command):
            return
        self.answered[stamp] = command
        if len(self.answered) > REMEMBERED_COMMANDS:
            self.answered.popitem(last=False)
        problem = contract.torque_value_problem(command, self.params.limits)
        if problem:
            self.rejections(contract.TORQUE_COMMAND, problem,
                            f"holding the last valid command, {self.last_command} N m")
            command = self.last_command
        self.last_command = command
        self.commands += 1
        if not self.started and self.lockstep and stamp == 0:
            # the hold at the start of a run, until the first command has passed the delay
            for j in range(self.model.delay_samples):
                self.apply(stamp + j * self.h_ns, self.params.controller.open_loop_torque_nm)
        self.started = True
        if self.lockstep:
            self.apply(stamp + self.delay_ns, command)
        else:
            due = stamp + self.delay_ns
            # late: it missed the sample interval [due, due + h] it was for (the
            # simulator has stepped past it holding the torque before)
            late_ns = self.get_clock().now().nanoseconds - (due + self.h_ns)
            if late_ns > 0:
                self.late += 1
                if self.first_late is None:
                    self.first_late = (
                        f"{sample_of(stamp, self.h_ns, self.first_command_stamp)} after the first "
                        f"command, stamped {stamp / 1e9:.6f} s, came {late_ns / 1e6:.3f} ms after "
                        "the end of its interval")
                    self.get_logger().error(f"{contract.TORQUE_COMMAND}: a late command: "
                                            f"{self.first_late} (counted; only the first is named)")
            heapq.heappush(self.pending, (due, command))

    def wait_for_controller(self, subscription):
        """Block until our reader of commands is matched with a writer of the run's
        controller node (expected_writers; "" = any writer). False if stopped first."""
        controller = self.writers.get(contract.TORQUE_COMMAND)
        started, said = time.monotonic(), False

        def there():
            if subscription.get_publisher_count() < 1:
                return False
            if controller is None:
                return True
            return any(f"{i.node_namespace.rstrip('/')}/{i.node_name}" == controller
                       for i in self.get_publishers_info_by_topic(subscription.topic_name))
        while not there():
            if not self.inbox.ok():
                return False
            if not said and time.monotonic() - started > PATIENCE_S:
                self.get_logger().info(f"waiting for a writer of {contract.TORQUE_COMMAND} of "
                                       f"{controller or 'any node'}")
                said = True
            time.sleep(DISCOVERY_POLL_S)
        return True

    def run(self):
        # The start-up gate. The simulator publishes its first sample only once our
        # /rig/motor_torque writer is there (and its samples have their readers), so
        # the writer is made only once our reader of commands has matched the
        # controller's writer: a controller that publishes at once, without waiting for
        # its readers (a plain rclpy node; ours waits), cannot answer the first sample
        # into a writer that is not yet matched with us, for a volatile writer never
        # sends a reader what it sent before they matched. Matching is one-sided: our
        # reader sees the writer when the controller's announcement has come, the
        # writer sees us when ours has reached it; both are sent in the same discovery
        # exchange, so controller_settle_s more (and the simulator's own discovery of
        # our new writer after it) lets the controller's side catch up. Commands that
        # come meanwhile wait in our reader (nothing takes them before the loop).
        # (the loop's topics go serialized: see contract, "serialized messages")
        subscription = self.inbox.subscribe(WrenchStamped, contract.TORQUE_COMMAND,
                                            self.on_command, self.qos, raw=True)
        if not self.wait_for_controller(subscription):
            return 0
        settle_until = time.monotonic() + self.settings["controller_settle_s"]
        while self.inbox.ok() and time.monotonic() < settle_until:
            time.sleep(DISCOVERY_POLL_S)
        self.motor_pub = self.inbox.publisher(WrenchStamped, contract.MOTOR_TORQUE, self.qos)
        self.resender = Resender(self, self.motor_pub, self.settings["resend_samples"],
                                 self.settings["reader_check_period_s"], "torques")
        # Take commands only once our torque has its readers: the chain is then ready
        # downstream when the simulator sees us.
        if not wait_for_all_readers(self, [self.motor_pub], self.settings["expected_readers"]):
            return 0
        self.resender.start()
        while self.inbox.ok():
            self.diagnostics.tick()
            if self.lockstep:
                self.resender.check()
            if self.lockstep or not self.pending:
                self.inbox.spin_once()
                continue
            due, command = self.pending[0]
            wait_s = (due - self.get_clock().now().nanoseconds) / 1e9
            if wait_s <= 0:
                heapq.heappop(self.pending)
                self.apply(due, command)
            else:
                self.inbox.spin_once(min(wait_s, WAIT_SLICE_S))
        return 0


def main(args=None):
    return node_main(ActuatorNode, PACKAGE)


if __name__ == "__main__":
    raise SystemExit(main())
