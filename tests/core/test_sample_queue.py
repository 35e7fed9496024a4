"""smc_controller_node.sample_queue: which samples the controller answers in the sequence, and
with which motor torque."""

from rig_core.model.converter import ConverterModel
from smc_controller_node.sample_queue import AHEAD, IN_SEQUENCE, REPEAT, SampleQueue
from smc_controller_node.torque_log import TorqueLog

H_NS = 10_000_000
CONVERTER = ConverterModel(delay_samples=2, min_torque_nm=22.62, max_torque_nm=float("inf"))


def handed_out(queue):
    """(index, place, torque) of every sample the queue hands out now."""
    out = []
    while (item := queue.next()) is not None:
        stamp, _, place, torque = item
        out.append((round(stamp / H_NS), place, torque))
    return out


def test_without_the_observer_every_sample_goes_at_once_and_a_repeat_is_off_the_sequence():
    queue = SampleQueue(H_NS, lockstep=True)
    for k in (0, 1, 2, 1, 3):  # 1 again: published once more to a new reader
        queue.add(k * H_NS, f"sample {k}")
    assert handed_out(queue) == [(0, IN_SEQUENCE, 0.0), (1, IN_SEQUENCE, 0.0),
                                 (2, IN_SEQUENCE, 0.0), (1, REPEAT, 0.0), (3, IN_SEQUENCE, 0.0)]
    assert queue.next_index == 4 and queue.answered == 4


def test_lockstep_a_stray_sample_ahead_leaves_the_sequence_where_it_was():
    queue = SampleQueue(H_NS, lockstep=True)
    for k in (0, 1, 10_000, 2):
        queue.add(k * H_NS, None)
    assert [place for _, place, _ in handed_out(queue)] == [IN_SEQUENCE, IN_SEQUENCE, AHEAD,
                                                            IN_SEQUENCE]
    assert queue.next_index == 3


def test_realtime_counts_from_the_first_sample_and_resumes_after_lost_ones():
    start_ns = 1_700_000_000 * 10**9
    queue = SampleQueue(H_NS, lockstep=False)
    for k in (0, 1, 4, 5):  # 2 and 3 lost
        queue.add(start_ns + k * H_NS, None)
    assert [place for _, place, _ in handed_out(queue)] == [IN_SEQUENCE] * 4
    assert queue.index(start_ns + 5 * H_NS) == 5 and queue.next_index == 6


def test_with_the_observer_a_sample_waits_for_the_torque_of_the_period_before():
    torques = TorqueLog(H_NS, True, CONVERTER, 2, 39.57)
    queue = SampleQueue(H_NS, lockstep=True, torques=torques)
    queue.add(0, None)
    queue.add(1 * H_NS, None)
    queue.add(0, None)  # a repeat behind the waiting sample keeps its place in the order
    assert handed_out(queue) == [(0, IN_SEQUENCE, 0.0)]  # the first needs no torque
    torques.add(0, 39.57)
    assert handed_out(queue) == [(1, IN_SEQUENCE, 39.57), (0, REPEAT, 0.0)]


def test_answer_now_is_add_and_next_for_a_sample_of_the_sequence_with_nothing_pending():
    queue = SampleQueue(H_NS, lockstep=True)
    assert queue.answer_now(0) and queue.answer_now(H_NS)
    assert not queue.answer_now(3 * H_NS)  # ahead: through the queue, as before
    queue.add(3 * H_NS, "sample 3")
    assert not queue.answer_now(2 * H_NS)  # one is pending: after it, in order
    queue.add(2 * H_NS, "sample 2")
    assert handed_out(queue) == [(3, AHEAD, 0.0), (2, IN_SEQUENCE, 0.0)]
    assert not queue.answer_now(H_NS)  # a repeat
    assert queue.answer_now(3 * H_NS) and queue.next_index == 4 and queue.answered == 4
    with_observer = SampleQueue(H_NS, lockstep=True,
                                torques=TorqueLog(H_NS, True, CONVERTER, 2, 39.57))
    assert not with_observer.answer_now(0)  # it may wait for a torque: always the queue
