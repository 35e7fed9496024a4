"""smc_controller_node: the rig's controller, the paper's sliding-mode controller or
any law of the core's registry (controller.law: smc, pi, soft_torque, impedance;
rig_core.model.controller). Computes T_c from each /rig/encoders sample and publishes
/rig/torque_command with that sample's stamp, and the law's internals on
/rig/controller_state (see rig_ros.contract).

controller.mode = predictive runs the same law on the state predicted one converter
delay ahead; controller.bit_speed_source = observer takes w_b and th_t - th_b from
the observer (rig_core.model.controller), which also needs /rig/motor_torque: sample k waits
(lockstep) for the torque stamped k - 1, and the estimate goes out on
/rig/bit_estimate.

Switching: controller.on_intervals_s switches at its instants (the first sample at
or after each); the service ~/enable (std_srvs/SetBool) switches at the next
sample. The latest of the two wins.

Live parameters: the set-point, lambda and every law's gains
(rig_core.model.controller.LIVE_KEYS) may be set while it runs (`ros2 param set
/smc_controller_node controller.omega_d 5.0`); the core checks the value as at start
(refused with its reason), and the law takes it from the next sample on. That sample is
stated: logged, in the run's report and on /rig/parameter_changes (stamped with it,
recorded in the bag), so that `rigctl simulate --change T:KEY=VALUE` runs the same
samples offline. Every other parameter is read-only. Off, it outputs the open-loop torque and its
integrals restart from zero at the next switch-on.

Bad input: a malformed, non-finite or implausible sample is rejected (counted,
logged) and answered with the last valid output. Stale input (realtime): after
stale_samples periods without a sample it commands the open-loop torque every
period and says so; when samples return it resumes with fresh integrals. Restarts
(lockstep): a new reader of /rig/torque_command (a restarted converter) gets the
recent commands again; a restarted controller starts with fresh integrals. A sample
that comes again (published once more to a new reader) gets the command made for it
again and changes nothing (smc_controller_node.sample_queue).
"""

import time

import threading

from geometry_msgs.msg import WrenchStamped
from rcl_interfaces.msg import ParameterEvent
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import SetBool

from rig_core._jit import direct
from rig_core.model.controller import (LAWS, LIVE_KEYS, control_config, control_step,
                                       new_memory, open_loop_output, record_command, reset_law,
                                       skip_sample)
from rig_core.model.schedule import controller_on_at, schedule_mask, switch_samples
from rig_ros import contract, parameters
from rig_ros.diagnostics import Diagnostics, Rejections
from rig_ros.inbox import WAIT_SLICE_S, Inbox
from rig_ros.node_main import main as node_main
from rig_ros.node_main import (Resender, expected_writers, wait_for_all_readers,
                                wait_for_writers)
from smc_controller_node.sample_queue import AHEAD, IN_SEQUENCE, REPEAT, SampleQueue
from smc_controller_node.torque_log import TorqueLog

PACKAGE = "smc_controller_node"


class SmcControllerNode(Node):
    def __init__(self):
        super().__init__(PACKAGE)
        self.params, self.settings = parameters.declare(self, PACKAGE, live=LIVE_KEYS)
        self.qos = qos = contract.rig_qos()
        self.inbox = Inbox(self, expected_writers(self.settings["expected_writers"],
                                                  self.get_namespace()))
        self.law = self.params.controller.law
        self.law_label = LAWS[self.law].label
        self.h_s = self.params.run.sample_period_s
        self.h_ns = contract.sample_period_ns(self.h_s)
        self.switches = switch_samples(self.params.controller.on_intervals_s, self.h_s)
        # controller_on_at of each sample index of the run, as the offline loop has it
        # (a later index, in realtime: controller_on_at)
        self.schedule = schedule_mask(self.params.controller.on_intervals_s, self.h_s,
                                      self.params.n_samples).tolist()
        self.control = control_config(self.params)
        self.memory = new_memory(self.control)
        self.use_observer = self.control.use_observer
        self.limits = self.params.limits
        # the kernel, loaded now, called without numba's dispatch (rig_core._jit.direct)
        self.control_step = direct(control_step, True, 0.0, 0.0, 0.0, 0.0, 0.0, self.control,
                                   new_memory(self.control))
        self.command_pub = self.inbox.publisher(WrenchStamped, contract.TORQUE_COMMAND, qos)
        self.state_pub = self.inbox.publisher(JointState, contract.CONTROLLER_STATE, qos)
        self.lockstep = self.settings["time_mode"] == "lockstep"
        self.estimate_pub = self.torques = None
        if self.control.use_observer:
            self.estimate_pub = self.inbox.publisher(JointState, contract.BIT_ESTIMATE, qos)
            self.torques = TorqueLog(self.h_ns, self.lockstep,
                                     self.control.converter, self.control.delay_samples,
                                     self.params.controller.open_loop_torque_nm)
            self.last_torque_stamp = contract.last_torque_stamp_ns(self.params, self.h_ns)
        self.queue = SampleQueue(self.h_ns, self.lockstep, self.torques)
        self.create_service(SetBool, "~/enable", self.on_enable)
        # live parameters: accepted in the service thread, applied at the next sample
        self.changes_pub = self.inbox.publisher(ParameterEvent, contract.PARAMETER_CHANGES, qos)
        self.pending_changes, self.changes_lock = None, threading.Lock()
        self.applied_changes = []  # [sample index, stamp ns, {key: value}]
        self.on = None          # current switch state
        self.scheduled = None   # what the schedule said at the last sample
        self.requested = None   # from ~/enable, applied at the next sample
        # the output while off: the answer to a rejected sample before any valid one,
        # and the stale-input fallback
        self.open_loop = open_loop_output(self.control)
        self.last_output = self.open_loop
        # lockstep: our recent commands, for a restarted converter and repeated samples
        self.resender = Resender(self, self.command_pub, self.settings["resend_samples"],
                                 self.settings["reader_check_period_s"], "commands")
        self.samples = 0
        self.repeats = 0  # samples that came again, answered again
        self.said_missed = False
        self.last_sample_s = None  # wall time of the last valid sample (realtime)
        self.stale_stamp = None    # realtime: the stamp of the last open-loop command
        self.stale = False
        self.stale_episodes = 0
        self.rejections = Rejections(self)
        self.diagnostics = Diagnostics(self, self.inbox, self.status,
                                       self.settings["diagnostics_period_s"])

    def status(self):
        values = {"time_mode": self.settings["time_mode"], "samples": self.samples,
                  "law": self.law, "controller_on": self.on, "stale_episodes": self.stale_episodes,
                  "samples_repeated": self.repeats,
                  "mode": self.params.controller.mode,
                  "bit_speed_source": self.params.controller.bit_speed_source,
                  "omega_d_rad_s": self.params.controller.omega_d,
                  "parameter_changes": len(self.applied_changes),
                  **self.rejections.values()}
        if self.control.use_observer:
            values["motor_torques_missed"] = self.torques.missed
        if self.stale:
            return "warn", "no encoder samples: commanding the open-loop torque", values
        return ("warn" if self.rejections.total else "ok"), "running", values

    def on_enable(self, request, response):
        self.requested = bool(request.data)
        response.success = True
        response.message = (f"{self.law_label} {'on' if request.data else 'off'} from the "
                            "next sample")
        self.get_logger().info(response.message)
        return response

    def on_live_change(self, changes, params):
        """A set of live parameters the core accepted (rig_ros.parameters), ``params``
        the run's with them: for the next sample. (In the service thread: the law's
        new configuration is made here, not in the loop, where it cost 150 ms.)"""
        control = control_config(params)
        with self.changes_lock:
            earlier = self.pending_changes[0] if self.pending_changes else {}
            self.pending_changes = ({**earlier, **changes}, params, control)
        self.get_logger().info(", ".join(f"{k} = {v}" for k, v in changes.items())
                               + ": accepted, from the next sample")

    def apply_changes(self, stamp, index):
        """The pending live parameters, from the sample ``index`` (stamped ``stamp``) on."""
        with self.changes_lock:
            (changes, self.params, self.control), self.pending_changes = \
                self.pending_changes, None
        self.applied_changes.append([index, stamp, changes])
        self.changes_pub.publish(contract.parameter_change_msg(
            stamp, self.get_fully_qualified_name(), changes))
        self.get_logger().info(", ".join(f"{k} = {v}" for k, v in changes.items())
                               + f" from the sample at t = {index * self.h_s:.6g} s "
                               f"(sample {index}, stamped {stamp / 1e9:.6f} s)")
        self.diagnostics.publish()

    def report(self):
        """What run_rig.sh's check reads (with the inbox's counts)."""
        return {"samples_answered": self.samples, "samples_repeated": self.repeats,
                "stale_episodes": self.stale_episodes,
                "rejected_values": dict(self.rejections.counts),
                "parameter_changes": self.applied_changes}

    def on_encoders(self, data):
        msg = contract.encoders_from_cdr(data)  # (stamp, positions, velocities)
        stamp = msg[0]
        if not self.lockstep:  # (lockstep: the queue knows the run's grid)
            problem = contract.realtime_stamp_problem(stamp, self.queue.first_stamp, self.h_ns,
                                                      self.get_clock().now().nanoseconds)
            if problem:
                self.rejections(contract.ENCODERS, problem, "ignored")
                return
        if self.queue.answer_now(stamp):  # (the usual case)
            self.answer(stamp, msg, IN_SEQUENCE, 0.0)
            return
        self.queue.add(stamp, msg)
        self.process_pending()

    def on_motor_torque(self, data):
        stamp, torque, _ = contract.wrench_from_cdr(data)
        problem = contract.torque_value_problem(torque, self.params.limits)
        if problem:
            self.rejections(contract.MOTOR_TORQUE, problem, "ignored (the observer holds the "
                            "previous torque)")
            return
        if self.lockstep:
            problem = contract.lockstep_stamp_problem(stamp, self.h_ns, self.last_torque_stamp)
        else:
            problem = contract.realtime_stamp_problem(stamp, self.queue.first_stamp, self.h_ns,
                                                      self.get_clock().now().nanoseconds)
        if problem:
            self.rejections(contract.MOTOR_TORQUE, problem, "ignored")
            return
        self.torques.add(stamp, torque)
        self.process_pending()

    def process_pending(self):
        """The samples the queue hands out (smc_controller_node.sample_queue). A bad sample of the
        sequence costs the observer its correction (control.skip_sample); a repeat gets
        the command made for it again; a stray one is rejected. Off the sequence, a
        sample is answered and changes nothing."""
        while (item := self.queue.next()) is not None:
            self.answer(*item)

    def answer(self, stamp, msg, place, torque):
        """Answer a sample the queue handed out (at ``place``; ``torque``: the motor torque
        of the period before it)."""
        if self.torques is not None:
            self.say_missed_torque(stamp)
        problem = contract.sample_problem(msg[1], msg[2], self.limits)
        if place == REPEAT and not problem:
            self.answer_repeat(stamp)
            return
        if place == AHEAD and not problem:
            problem = (f"a sample stamped {stamp / 1e9:.6f} s, ahead of the one expected "
                       f"next ({self.queue.next_index * self.h_s:.6f} s)")
        if not problem:
            self.samples += 1
            self.process(msg, torque)
            return
        self.rejections(contract.ENCODERS, problem, "answered with the last valid command")
        if place == IN_SEQUENCE:
            skip_sample(self.memory, self.control, torque, self.last_output.torque_nm)
            self.publish(stamp, self.last_output, recorded=True)
        else:
            self.send(stamp, self.last_output, keep=False)

    def say_missed_torque(self, stamp):
        if self.torques is not None and self.torques.missed and not self.said_missed:
            self.said_missed = True
            self.get_logger().warning(
                f"{contract.MOTOR_TORQUE} stamped {(stamp - self.h_ns) / 1e9:.6f} s is missing "
                "and a later one came (it was sent before this node subscribed): the observer "
                "takes what the converter made of our own command (counted on /diagnostics "
                "as motor_torques_missed)")

    def answer_repeat(self, stamp):
        """The command made for the sample stamped ``stamp`` again (or the last one, if it
        is no longer kept)."""
        self.repeats += 1
        for command in self.resender.messages:
            if contract.raw_stamp(command) == stamp:
                self.command_pub.publish(command)
                return
        self.send(stamp, self.last_output, keep=False)

    def process(self, msg, previous_motor_torque_nm):
        """A valid sample of the sequence (encoders_from_cdr): its command."""
        stamp, (theta_t, theta_b), (omega_t, omega_b) = msg
        if not self.lockstep:
            self.last_sample_s = time.monotonic()
            self.stale_stamp = stamp
            if self.stale:
                self.stale = False
                reset_law(self.memory)
                self.get_logger().info(f"{contract.ENCODERS} samples are back: the "
                                       f"{self.law_label} resumes with fresh integrals")
                self.diagnostics.publish()
        index = self.queue.index(stamp)
        scheduled = (self.schedule[index] if 0 <= index < len(self.schedule)
                     else controller_on_at(index, self.switches))
        if scheduled != self.scheduled:
            self.on = self.scheduled = scheduled
        if self.requested is not None:
            self.on, self.requested = self.requested, None
        if self.pending_changes is not None:
            self.apply_changes(stamp, index)
        output, _, _ = self.control_step(bool(self.on), theta_t, theta_b, omega_t, omega_b,
                                         float(previous_motor_torque_nm), self.control,
                                         self.memory)
        if self.use_observer:  # (self.publish(stamp, output, recorded=True), inline)
            self.torques.sent(output.torque_nm)
        self.last_output = output
        self.send(stamp, output)
        if self.use_observer and self.estimate_pub.has_readers():
            self.estimate_pub.publish(contract.bit_estimate_msg(stamp, self.memory.estimate))

    def publish(self, stamp, output, recorded=False):
        """Send the command of a sample of the sequence (``recorded``: it is in the
        controller's line already)."""
        if not recorded:
            record_command(self.memory, self.control, output.torque_nm)
        if self.use_observer:
            self.torques.sent(output.torque_nm)
        self.last_output = output
        self.send(stamp, output)

    def send(self, stamp, output, keep=True):
        """Publish a command and the controller's state (``keep``: among those resent to
        a restarted converter)."""
        command = contract.wrench_cdr(stamp, output.torque_nm)
        self.command_pub.publish(command)
        if self.state_pub.has_readers():  # (a recorder, a viewer)
            self.state_pub.publish(contract.controller_state_msg(stamp, output, self.law))
        if self.lockstep and keep:
            self.resender.messages.append(command)

    def check_stale(self):
        """Realtime: no sample for stale_samples periods -> the open-loop torque, each
        period, stamped on the run's grid after the last sample."""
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
        self.stale_stamp += self.h_ns
        self.publish(self.stale_stamp, self.open_loop)
        self.last_sample_s += self.h_s  # once per period

    def run(self):
        # Take samples only once our commands have their readers (see actuator_node).
        # With the observer, also once the converter's torques reach us.
        publishers = [self.command_pub, self.state_pub]
        torque_sub = None
        if self.control.use_observer:
            publishers.append(self.estimate_pub)
            torque_sub = self.inbox.subscribe(WrenchStamped, contract.MOTOR_TORQUE,
                                              self.on_motor_torque, self.qos, raw=True)
        if not (wait_for_all_readers(self, publishers, self.settings["expected_readers"])
                and (torque_sub is None or wait_for_writers(self, torque_sub, 1))):
            return 0
        self.resender.start()
        # (the loop's topics go serialized: see contract, "serialized messages")
        self.inbox.subscribe(JointState, contract.ENCODERS, self.on_encoders, self.qos, raw=True)
        while self.inbox.ok():
            self.inbox.spin_once(self.h_s if not self.lockstep else WAIT_SLICE_S)
            if self.lockstep:
                self.resender.check()
            else:
                self.check_stale()
            self.diagnostics.tick()
        return 0


def main(args=None):
    return node_main(SmcControllerNode, PACKAGE)


if __name__ == "__main__":
    raise SystemExit(main())
