"""The motor torques the observer needs: for the sample stamped t_k, the torque applied
over [t_{k-1}, t_k] (/rig/motor_torque stamped t_{k-1}). No ROS in here, so it is
tested on its own (tests/core/test_torque_log.py)."""

import collections

from rig_core.model.converter import saturate

MISSING = None  # lockstep: not here yet, wait


class TorqueLog:
    """Motor torques by stamp, and the converter model of the controller's own commands
    for a torque that will never come (sent before the controller subscribed).

    lockstep: the torque of the period is waited for while it may still come (no later
    one has); realtime: the latest one stands in for one not here yet."""

    def __init__(self, sample_period_ns, lockstep, converter, delay_samples, initial_torque_nm):
        self.h_ns, self.lockstep, self.converter = sample_period_ns, lockstep, converter
        self.torques = {}    # stamp (ns) -> torque applied from it (N m)
        self.newest = None   # (stamp, torque) of the newest one received
        # our last d + 1 commands: the oldest is the one the converter applied last period
        self.own_commands = collections.deque([initial_torque_nm] * (delay_samples + 1),
                                              maxlen=delay_samples + 1)
        self.missed = 0

    def add(self, stamp_ns, torque_nm):
        self.torques[stamp_ns] = torque_nm
        if self.newest is None or stamp_ns >= self.newest[0]:
            self.newest = (stamp_ns, torque_nm)

    def sent(self, command_nm):
        """A command the controller sent (one per sample)."""
        self.own_commands.append(command_nm)

    def before(self, stamp_ns):
        """The torque of the period before the sample stamped ``stamp_ns``, or MISSING.
        Torques up to that period are forgotten once it is answered."""
        wanted = stamp_ns - self.h_ns
        if wanted in self.torques:
            torque = self.torques[wanted]
        elif self.lockstep and (self.newest is None or self.newest[0] <= wanted):
            return MISSING
        elif not self.lockstep and self.newest is not None:
            torque = self.newest[1]
        else:  # missed for good: what the converter made of our command d samples before
            self.missed += 1
            torque = saturate(self.own_commands[0], self.converter)
        for old in [s for s in self.torques if s <= wanted]:
            del self.torques[old]
        return torque
