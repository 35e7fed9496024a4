"""smc_controller_node: the paper's sliding-mode controller. Computes T_c from each
/rig/encoders sample and publishes /rig/torque_command with that sample's stamp,
and its internals on /rig/controller_state (see rig_ros.contract).

Switching: controller.on_intervals_s switches at its instants (the first sample at
or after each); the service ~/enable (std_srvs/SetBool) switches at the next
sample. The latest of the two wins. Off, it outputs the open-loop torque and its
integrals restart from zero at the next switch-on.

Bad input: a malformed, non-finite or implausible sample is rejected (counted,
logged) and answered with the last valid output. Stale input (realtime): after
stale_samples periods without a sample it commands the open-loop torque every
period and says so; when samples return it resumes with fresh integrals. Restarts
(lockstep): a new reader of /rig/torque_command (a restarted converter) gets the
recent commands again; a restarted controller starts with fresh integrals.
"""

import collections
import time

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from rig_core.controller import initial_state, smc_step
from rig_core.simulate import controller_on_at, switch_samples
from rig_ros import contract, parameters
from rig_ros.diagnostics import Diagnostics, Rejections
from rig_ros.inbox import WAIT_SLICE_S, Inbox
from rig_ros.node_main import main as node_main
from rig_ros.node_main import ReaderWatch, wait_for_all_readers

PACKAGE = "smc_controller_node"


class SmcControllerNode(Node):
    def __init__(self):
        super().__init__(PACKAGE)
        self.params, self.settings = parameters.declare(self, PACKAGE)
        self.qos = qos = contract.rig_qos()
        self.inbox = Inbox(self)
        self.gains = self.params.smc_gains()
        self.h_s = self.params.run.sample_period_s
        self.h_ns = contract.sample_period_ns(self.h_s)
        self.switches = switch_samples(self.params.controller.on_intervals_s, self.h_s)
        smc_step(initial_state(), True, 0.0, 0.0, 0.0, self.h_s, self.gains)  # load the kernel
        self.command_pub = self.inbox.publisher(WrenchStamped, contract.TORQUE_COMMAND, qos)
        self.state_pub = self.inbox.publisher(JointState, contract.CONTROLLER_STATE, qos)
        self.create_service(SetBool, "~/enable", self.on_enable)
        self.smc = initial_state()
        self.on = None          # current switch state
        self.scheduled = None   # what the schedule said at the last sample
        self.requested = None   # from ~/enable, applied at the next sample
        self.first_stamp = None
        # the output while off: the answer to a rejected sample before any valid one,
        # and the stale-input fallback
        _, self.open_loop = smc_step(initial_state(), False, 0.0, 0.0, 0.0, self.h_s, self.gains)
        self.last_output = self.open_loop
        self.lockstep = self.settings["time_mode"] == "lockstep"
        self.history = collections.deque(maxlen=self.settings["resend_samples"])
        self.samples = 0
        self.last_sample_s = None  # wall time of the last valid sample (realtime)
        self.stale = False
        self.stale_episodes = 0
        self.rejections = Rejections(self)
        self.diagnostics = Diagnostics(self, self.inbox, self.status,
                                       self.settings["diagnostics_period_s"])

    def status(self):
        values = {"time_mode": self.settings["time_mode"], "samples": self.samples,
                  "smc_on": self.on, "stale_episodes": self.stale_episodes,
                  **self.rejections.values()}
        if self.stale:
            return "warn", "no encoder samples: commanding the open-loop torque", values
        return ("warn" if self.rejections.total else "ok"), "running", values

    def on_enable(self, request, response):
        self.requested = bool(request.data)
        response.success = True
        response.message = f"SMC {'on' if request.data else 'off'} from the next sample"
        self.get_logger().info(response.message)
        return response

    def sample_index(self, stamp_ns):
        if self.first_stamp is None:
            self.first_stamp = stamp_ns if self.settings["time_mode"] == "realtime" else 0
        return round((stamp_ns - self.first_stamp) / self.h_ns)

    def on_encoders(self, msg):
        problem = contract.encoders_problem(msg, self.params.limits)
        if problem:
            self.rejections(contract.ENCODERS, problem, "answered with the last valid command")
            self.publish(contract.from_stamp(msg.header.stamp), self.last_output)
            return
        stamp, theta_t, theta_b, omega_t, omega_b = contract.read_encoders(msg)
        self.samples += 1
        if not self.lockstep:
            self.last_sample_s = time.monotonic()
            if self.stale:
                self.stale = False
                self.smc = initial_state()
                self.get_logger().info(f"{contract.ENCODERS} samples are back: the SMC resumes "
                                       "with fresh integrals")
                self.diagnostics.publish()
        scheduled = controller_on_at(self.sample_index(stamp), self.switches)
        if scheduled != self.scheduled:
            self.on = self.scheduled = scheduled
        if self.requested is not None:
            self.on, self.requested = self.requested, None
        self.smc, output = smc_step(self.smc, self.on, omega_t, theta_t - theta_b, omega_b,
                                    self.h_s, self.gains)
        self.publish(stamp, output)

    def publish(self, stamp, output):
        self.last_output = output
        command = contract.wrench_msg(stamp, output.torque_nm)
        self.command_pub.publish(command)
        self.state_pub.publish(contract.controller_state_msg(stamp, output))
        if self.lockstep:
            self.history.append(command)

    def check_readers(self):
        """Lockstep: a new reader of our commands (a restarted converter) gets the recent
        ones again; what it missed while it was away would stall the loop."""
        if self.new_readers.appeared() and self.history:
            self.get_logger().warning(
                f"a new reader of {contract.TORQUE_COMMAND}: publishing the last "
                f"{len(self.history)} commands again")
            for command in self.history:
                self.command_pub.publish(command)

    def check_stale(self):
        """Realtime: no sample for stale_samples periods -> the open-loop torque, each
        period, stamped now."""
        if self.last_sample_s is None:
            return
        silent_s = time.monotonic() - self.last_sample_s
        if silent_s < self.settings["stale_samples"] * self.h_s:
            return
        if not self.stale:
            self.stale = True
            self.stale_episodes += 1
            self.get_logger().warning(
                f"no {contract.ENCODERS} sample for {silent_s:.3f} s "
                f"({self.settings['stale_samples']} periods): commanding the open-loop torque "
                f"{self.params.controller.open_loop_torque_nm} N m until samples return")
            self.diagnostics.publish()
        self.publish(self.get_clock().now().nanoseconds, self.open_loop)
        self.last_sample_s += self.h_s  # once per period

    def run(self):
        # Take samples only once our commands have their readers (see actuator_node).
        if not wait_for_all_readers(self, [self.command_pub, self.state_pub],
                                    self.settings["expected_readers"]):
            return 0
        self.new_readers = ReaderWatch(self.command_pub, self.settings["reader_check_period_s"])
        self.inbox.subscribe(JointState, contract.ENCODERS, self.on_encoders, self.qos)
        while self.inbox.ok():
            self.inbox.spin_once(self.h_s if not self.lockstep else WAIT_SLICE_S)
            if self.lockstep:
                self.check_readers()
            else:
                self.check_stale()
            self.diagnostics.tick()
        return 0


def main(args=None):
    return node_main(SmcControllerNode, PACKAGE)


if __name__ == "__main__":
    raise SystemExit(main())
