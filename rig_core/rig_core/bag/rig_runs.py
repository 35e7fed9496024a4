"""The rig's topics in a bag and a run's samples from them (rigctl metrics, plot).

A rig recorded in a namespace (run_rig.sh --namespace rig2) has its topics under it
(/rig2/rig/encoders): they are read as the contract's names; a bag with two rigs'
topics is refused (which one?)."""

from rig_core.bag.layout import BagError, ContentProblem
from rig_core.bag.reader import Decoders, check_damage, iter_raw
from rig_core.topics import (BIT_ESTIMATE, BIT_LOAD, ENCODERS, MOTOR_TORQUE, PARAMETER_CHANGES,
                             RIG_TOPICS, TORQUE_COMMAND, TYPES, split_namespace)

RIG_TOPIC_TYPES = {topic: TYPES[topic] for topic in RIG_TOPICS}
# /rig/controller_state: its first three positions are the law's internals (named by
# the law: rig_core.model.controller.LAWS), then command_torque and enabled ->
# Trajectory columns
CONTROLLER_STATE_COLUMNS = ("internal_1", "internal_2", "internal_3", None, "controller_on")
WRENCH_COLUMNS = {BIT_LOAD: "bit_torque_nm", TORQUE_COMMAND: "command_torque_nm",
                  MOTOR_TORQUE: "motor_torque_nm"}


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


class _Unused(ValueError):
    """Why a rig message is not used: a phrase that follows "N messages"."""


def _pair(name, values):
    if len(values) != 2:
        raise _Unused(f"with {len(values)} {name}, not 2")
    return values


def _rig_fields(topic, msg):
    """{column: value} of one message of a rig topic, as rig_ros.contract lays it out."""
    if topic == ENCODERS:  # [top drive, bit]
        theta_t, theta_b = _pair("positions", msg.position)
        omega_t, omega_b = _pair("velocities", msg.velocity)
        return {"theta_t_rad": theta_t, "theta_b_rad": theta_b,
                "omega_t_rad_s": omega_t, "omega_b_rad_s": omega_b}
    if topic in WRENCH_COLUMNS:
        return {WRENCH_COLUMNS[topic]: msg.wrench.torque.z}
    if topic == BIT_ESTIMATE:  # the observer's: [twist, bit]
        return {"twist_estimate_rad": _pair("positions", msg.position)[0],
                "omega_b_estimate_rad_s": _pair("velocities", msg.velocity)[1]}
    if len(msg.position) != len(msg.name):  # the controller's state
        raise _Unused(f"with {len(msg.name)} names and {len(msg.position)} positions")
    if len(msg.position) != len(CONTROLLER_STATE_COLUMNS) or msg.name[4] != "enabled":
        raise _Unused(f"with {len(msg.name)} internals, not the contract's "
                      f"{len(CONTROLLER_STATE_COLUMNS)} (3 of the law's, command_torque, enabled)")
    return {column: value for column, value in zip(CONTROLLER_STATE_COLUMNS, msg.position)
            if column}


class _RigNamespace:
    """The rig's topics (``topics``, contract names) in a bag, in whatever namespace it
    was recorded: the first of them met sets it; one in another namespace is refused."""

    def __init__(self, path, topics=RIG_TOPICS):
        self.path, self.topics, self.namespace, self.known = path, topics, None, {}

    def contract_topic(self, name):
        """The contract's name of a bag topic of the rig, None for any other."""
        if name not in self.known:
            self.known[name] = None
            split = split_namespace(name, self.topics)
            if split:
                namespace, topic = split
                if self.namespace not in (None, namespace):
                    raise BagError(f"{self.path}: it holds the topics of two rigs ("
                                   f"namespaces {self.namespace} and {namespace}): record "
                                   "one rig per bag")
                self.namespace, self.known[name] = namespace, topic
        return self.known[name]


def rig_samples(path, damage=None):
    """The rig's samples in a bag, by stamp: {column: array}, with the names of
    rig_core.study.simulate.COLUMNS (those the topics carry; the rest NaN).

    time_s counts from the first encoder sample (0 in lockstep, where stamps are
    sim time from 0); a sample without its command, torque or state has NaN there.
    A damaged bag gives every intact sample, its damage into ``damage`` (see iter_raw).
    A message not of its topic's type (RIG_TOPIC_TYPES), not of the contract's shape,
    or that does not decode is not used: counted, and said in ``damage`` (as a
    ContentProblem).
    """
    import numpy as np
    from rig_core.study.simulate import COLUMNS
    rows, decoders, problems = {}, Decoders(), []
    ignored = {}  # (topic, why) -> [count]: the messages not used
    rig = _RigNamespace(path)
    for raw in iter_raw(path, damage=problems):
        topic = rig.contract_topic(raw.topic)
        if topic is None:
            continue
        expected = RIG_TOPIC_TYPES[topic]
        try:
            if raw.type != expected:
                raise _Unused(f"of type {raw.type or 'unknown'}, not {expected}")
            try:
                msg = decoders.decode(raw.schema, "cdr", raw.data)
            except Exception as exc:  # noqa: BLE001 - whatever bad CDR makes the decoder raise
                raise _Unused(f"not decodable as {expected} ({type(exc).__name__}: "
                              f"{exc})") from None
            if msg is None:
                raise _Unused("without a ros2msg schema to decode them with")
            fields = _rig_fields(topic, msg)
        except _Unused as why:
            ignored[(raw.topic, str(why))] = ignored.get((raw.topic, str(why)), 0) + 1
            continue
        rows.setdefault(_stamp_ns(msg), {}).update(fields)
    for (topic, why), count in ignored.items():
        problems.append(ContentProblem(
            f"{topic}: {count} message{'s' if count > 1 else ''} {why}, ignored"))
    stamps = sorted(s for s, row in rows.items() if "omega_b_rad_s" in row)
    if not stamps:
        raise BagError(f"{path}: no {ENCODERS} samples"
                       + (f" ({'; '.join(problems)})" if problems else ""))
    check_damage(damage, problems)
    out = {name: np.array([rows[s].get(name, np.nan) for s in stamps])
           for name in COLUMNS if name != "time_s"}
    out["time_s"] = (np.array(stamps, dtype=np.int64) - stamps[0]) / 1e9
    out["stamp_ns"] = np.array(stamps, dtype=np.int64)
    return out


def parameter_changes(path):
    """The controller's live parameter changes in a bag (/rig/parameter_changes), as
    ``rigctl simulate --change`` takes them: [(T s, key, value)], T counted from the
    first encoder sample (the sample they apply from); NaN -> None (the rule)."""
    import math
    first, changes, decoders = None, [], Decoders()
    rig = _RigNamespace(path, (ENCODERS, PARAMETER_CHANGES))
    for raw in iter_raw(path):
        topic = rig.contract_topic(raw.topic)
        if topic is None:
            continue
        msg = decoders.decode(raw.schema, "cdr", raw.data)
        if topic == ENCODERS:
            stamp = _stamp_ns(msg)
            first = stamp if first is None else min(first, stamp)
            continue
        stamp = msg.stamp.sec * 1_000_000_000 + msg.stamp.nanosec
        for p in msg.changed_parameters:
            value = p.value.double_value
            changes.append((stamp, p.name, None if math.isnan(value) else value))
    origin = first or 0
    return [((stamp - origin) / 1e9, key, value) for stamp, key, value in sorted(changes)]
