"""The order in which the controller answers /rig/encoders samples. No ROS in here, so
it is tested on its own (tests/core/test_sample_queue.py).

Samples are answered in the order they came, each once: with the observer, a sample of
the sequence first waits for the motor torque of the period before it (TorqueLog;
lockstep). Off the sequence are a repeat of a sample already answered (the simulator
publishes samples again to a new reader) and, in lockstep, a stray one stamped ahead
of the sample expected next; the controller answers them and they change nothing. In
realtime a later sample than expected means lost ones, and the sequence resumes there.
"""

import collections

from smc_controller_node.torque_log import MISSING

IN_SEQUENCE, REPEAT, AHEAD = "in sequence", "repeat", "ahead"


class SampleQueue:
    def __init__(self, sample_period_ns, lockstep, torques=None):
        """``torques``: the observer's TorqueLog, or None without the observer."""
        self.h_ns, self.lockstep, self.torques = sample_period_ns, lockstep, torques
        self.pending = collections.deque()  # (stamp ns, sample), in the order they came
        self.first_stamp = 0 if lockstep else None  # realtime: from the first sample
        self.next_index = None  # the index of the sample expected next
        self.answered = 0       # samples of the sequence handed out

    def index(self, stamp_ns):
        """The sample's index: t = k h from 0 (lockstep) or from the first sample."""
        if self.first_stamp is None:
            self.first_stamp = stamp_ns
        return round((stamp_ns - self.first_stamp) / self.h_ns)

    def add(self, stamp_ns, sample):
        self.pending.append((stamp_ns, sample))

    def answer_now(self, stamp_ns):
        """True if the sample stamped ``stamp_ns`` is the next of the sequence and goes
        out at once (none pending, no motor torque to wait for: without the observer):
        it is then handed out as by add() and next(), in sequence with torque 0. The
        controller's usual case, without the queue; else add() it."""
        if self.pending or self.torques is not None:
            return False
        if self.first_stamp is None:
            self.first_stamp = stamp_ns
        index = round((stamp_ns - self.first_stamp) / self.h_ns)
        if self.next_index is not None and index != self.next_index:
            return False
        self.answered += 1
        self.next_index = index + 1
        return True

    def place(self, stamp_ns, index=None):
        if index is None:
            index = self.index(stamp_ns)
        if self.next_index is None or index == self.next_index:
            return IN_SEQUENCE
        if index < self.next_index:
            return REPEAT
        return AHEAD if self.lockstep else IN_SEQUENCE

    def next(self):
        """(stamp ns, sample, place, motor torque N m of the period before it) of the next
        sample to answer, or None: none pending, or the first waits for its torque. The
        torque is 0 off the sequence, without the observer, and for the first sample."""
        if not self.pending:
            return None
        stamp, sample = self.pending[0]
        if self.first_stamp is None:
            self.first_stamp = stamp
        index = round((stamp - self.first_stamp) / self.h_ns)  # (self.index, inline)
        place = self.place(stamp, index)
        torque = 0.0
        if place == IN_SEQUENCE and self.torques is not None and self.answered > 0:
            torque = self.torques.before(stamp)
            if torque is MISSING:
                return None
        self.pending.popleft()
        if place == IN_SEQUENCE:
            self.answered += 1
            self.next_index = index + 1
        return stamp, sample, place, torque
