"""smc_controller_node: the paper's sliding-mode controller. Computes T_c from each
/rig/encoders sample and publishes /rig/torque_command with that sample's stamp,
and its internals on /rig/controller_state (see rig_ros.contract).

Switching: controller.on_intervals_s switches at its instants (the first sample at
or after each); the service ~/enable (std_srvs/SetBool) switches at the next
sample. The latest of the two wins. Off, it outputs the open-loop torque and its
integrals restart from zero at the next switch-on.
"""

import math

from geometry_msgs.msg import WrenchStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from rig_core.controller import initial_state, smc_step
from rig_core.simulate import controller_on_at, switch_samples
from rig_ros import contract, parameters
from rig_ros.inbox import Inbox
from rig_ros.node_main import main as node_main
from rig_ros.node_main import wait_for_all_readers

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
        self.last_output = None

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
        stamp, theta_t, theta_b, omega_t, omega_b = contract.read_encoders(msg)
        if not all(map(math.isfinite, (theta_t, theta_b, omega_t, omega_b))):
            self.get_logger().error("refused a non-finite encoder sample; holding the last "
                                    "command", throttle_duration_sec=1.0)
            if self.last_output is not None:
                self.publish(stamp, self.last_output)
            return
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
        self.command_pub.publish(contract.wrench_msg(stamp, output.torque_nm))
        self.state_pub.publish(contract.controller_state_msg(stamp, output))

    def run(self):
        # Take samples only once our commands have their readers (see actuator_node).
        if not wait_for_all_readers(self, [self.command_pub, self.state_pub],
                                    self.settings["expected_readers"]):
            return 0
        self.inbox.subscribe(JointState, contract.ENCODERS, self.on_encoders, self.qos)
        while self.inbox.ok():
            self.inbox.spin_once()
        return 0


def main(args=None):
    return node_main(SmcControllerNode, PACKAGE)


if __name__ == "__main__":
    raise SystemExit(main())
