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
"""

import heapq

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node

from rig_core._jit import direct
from rig_core.model.converter import saturate
from rig_ros import contract, parameters
from rig_ros.diagnostics import Diagnostics, Rejections
from rig_ros.inbox import WAIT_SLICE_S, Inbox
from rig_ros.node_main import main as node_main
from rig_ros.node_main import Resender, expected_writers, wait_for_all_readers

PACKAGE = "actuator_node"


class ActuatorNode(Node):
    def __init__(self):
        super().__init__(PACKAGE)
        self.params, self.settings = parameters.declare(self, PACKAGE)
        self.qos = qos = contract.rig_qos()
        self.inbox = Inbox(self, expected_writers(self.settings["expected_writers"]))
        self.model = self.params.converter_model()
        # the kernel, loaded now, called without numba's dispatch (rig_core._jit.direct)
        self.saturate = direct(saturate, 0.0, self.model)
        self.h_ns = contract.sample_period_ns(self.params.run.sample_period_s)
        self.lockstep = self.settings["time_mode"] == "lockstep"
        # lockstep counts whole samples; realtime delays by the ROS clock
        self.delay_ns = (self.model.delay_samples * self.h_ns if self.lockstep
                         else round(self.params.actuator.delay_s * 1e9))
        self.motor_pub = self.inbox.publisher(WrenchStamped, contract.MOTOR_TORQUE, qos)
        # realtime: a heap of (due stamp ns, command N m): the earliest is released first,
        # whatever order they came in
        self.pending = []
        self.first_command_stamp = None  # realtime: the grid's origin
        self.last_command_stamp = (self.params.n_samples - 1) * self.h_ns  # lockstep
        self.resender = Resender(self, self.motor_pub, self.settings["resend_samples"],
                                 self.settings["reader_check_period_s"], "torques")
        self.started = False
        self.last_command = self.params.controller.open_loop_torque_nm
        self.commands = 0
        self.rejections = Rejections(self)
        self.diagnostics = Diagnostics(self, self.inbox, self.status,
                                       self.settings["diagnostics_period_s"])

    def status(self):
        values = {"time_mode": self.settings["time_mode"], "commands": self.commands,
                  "last_command_nm": self.last_command, "pending": len(self.pending),
                  **self.rejections.values()}
        return ("warn" if self.rejections.total else "ok"), "running", values

    def report(self):
        """What run_rig.sh's check reads (with the inbox's counts)."""
        return {"commands": self.commands, "rejected_values": dict(self.rejections.counts)}

    def stamp_problem(self, stamp):
        if self.lockstep:
            return contract.lockstep_stamp_problem(stamp, self.h_ns, self.last_command_stamp,
                                                   "a command")
        return contract.realtime_stamp_problem(stamp, self.first_command_stamp, self.h_ns,
                                               self.get_clock().now().nanoseconds)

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
            heapq.heappush(self.pending, (stamp + self.delay_ns, command))

    def run(self):
        # Take commands only once our torque has its readers: the chain is then ready
        # downstream when the controller sees us (and the simulator the controller).
        if not wait_for_all_readers(self, [self.motor_pub], self.settings["expected_readers"]):
            return 0
        self.resender.start()
        # (the loop's topics go serialized: see contract, "serialized messages")
        self.inbox.subscribe(WrenchStamped, contract.TORQUE_COMMAND, self.on_command, self.qos,
                             raw=True)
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
