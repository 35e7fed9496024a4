"""Was the run whole? The check run_rig.sh makes at the end of every graph run.

Each node writes a report when it stops (rig_ros.node_main.write_report): per topic,
the distinct sample stamps it published and received, and how many messages it
rejected for their writer (a writer not of this run) or their value. Here those are
compared, topic by topic, against what the run had to carry:

- the plant (rig_sim_node or daq_bridge_node) published every sample of the run;
- every sample reached the controller and was answered (/rig/torque_command);
- every command reached the converter, every motor torque the plant needed reached it;
- every message on a sample instant of the run reached each observer (rig_monitor,
  the recorder);
- nothing was rejected: no message from a writer outside the run, no bad value.

Anything short of that is a problem, named with its topic, node and count; a run
with a problem is partial and run_rig.sh exits EXIT_INCOMPLETE. No ROS in here.

The controller may be a user's own (run_rig.sh --controller, --controller-cmd): it
writes no report, so what it received is not known, and what it sent is judged by
what its readers (the converter, the observers) got, as for a restarted node.
"""

import json

import numpy as np

from rig_core.topics import (BIT_ESTIMATE, BIT_LOAD, CLOCK, CONTROLLER_NODE, CONTROLLER_STATE,
                             ENCODERS, MOTOR_TORQUE, PARAMETER_CHANGES, TORQUE_COMMAND)

EXIT_INCOMPLETE = 3
OBSERVERS = ("rig_monitor", "recorder")
# A missing-stamp list in a problem shows this many stamps at most.
SHOWN_STAMPS = 3


def stamp_runs(stamps):
    """Sorted distinct stamps (ns) as [[first, step, count], ...]: a whole run's
    samples are one entry. None (a message without a stamp) is left out."""
    values = np.array(sorted(s for s in stamps if s is not None), dtype=np.int64)
    runs, i = [], 0
    while i < len(values):
        if i + 1 == len(values):
            runs.append([int(values[i]), 0, 1])
            break
        step = values[i + 1] - values[i]
        j = i + 1
        while j + 1 < len(values) and values[j + 1] - values[j] == step:
            j += 1
        runs.append([int(values[i]), int(step), int(j - i + 1)])
        i = j + 1
    return runs


def expand_runs(runs):
    """The stamps of stamp_runs' output, as a sorted int64 array."""
    parts = [first + step * np.arange(count, dtype=np.int64) for first, step, count in runs]
    return np.concatenate(parts) if parts else np.zeros(0, dtype=np.int64)


class RunFacts:
    """What the run was asked to do: ``n_samples`` at ``sample_period_ns``, the
    converter's ``delay_samples``, ``time_mode``, the plant ("sim" or "daq"), whether
    the observer (/rig/bit_estimate, motor torques to the controller) and a recorder
    took part, and the controller's ROS node name (``controller_node``: ours,
    smc_controller_node, or a user's own, which writes no report)."""

    def __init__(self, n_samples, sample_period_ns, delay_samples, time_mode, plant="sim",
                 observer=False, recorder=False, respawned=(), controller_node=CONTROLLER_NODE,
                 foreign_controller=None):
        self.n, self.h_ns, self.d = n_samples, sample_period_ns, delay_samples
        self.time_mode, self.plant = time_mode, plant
        self.controller_node = controller_node
        # a controller started as the user's (run_rig.sh --controller-cmd, or a package
        # not ours) writes no report, whatever its name; by default: any not named ours
        self.foreign_controller = (controller_node != CONTROLLER_NODE
                                   if foreign_controller is None else foreign_controller)
        self.observer, self.recorder = observer, recorder
        # nodes restarted mid-run (--respawn): the report is their last process's, so
        # what they sent is judged by what their readers got, what they received not at all
        self.respawned = frozenset(respawned)
        # {node: how many times it was restarted} (a node named once per restart)
        self.restarts = {node: list(respawned).count(node) for node in sorted(self.respawned)}

    @property
    def plant_node(self):
        return "rig_sim_node" if self.plant == "sim" else "daq_bridge_node"

    @property
    def converter_node(self):
        return "actuator_node" if self.plant == "sim" else "daq_bridge_node"


def _stamps(report, kind, topic):
    return expand_runs((report or {}).get(f"{kind}_stamps", {}).get(topic, []))


def _missing(required, got):
    return np.setdiff1d(required, got, assume_unique=False)


def check(reports, facts):
    """{"complete": bool, "problems": [str], "warnings": [str], "topics": [row]} for
    the reports {node: report} of a run; a row is (topic, writer, sent, reader,
    received, missing)."""
    problems, warnings, rows = [], [], []
    plant = reports.get(facts.plant_node)
    if plant is None:
        return {"complete": False, "problems": [f"{facts.plant_node} left no report: the run's "
                                                "samples cannot be checked"],
                "warnings": [], "topics": [], "restarts": facts.restarts}
    samples = _stamps(plant, "published", ENCODERS)
    if len(samples) < facts.n:
        problems.append(f"short run: {facts.plant_node} published {len(samples)} of the "
                        f"{facts.n} samples asked for")
    if not len(samples):
        return {"complete": False, "problems": problems, "warnings": warnings, "topics": rows,
                "restarts": facts.restarts}
    first, last = samples[0], samples[-1]
    h, d = facts.h_ns, facts.d
    in_run = lambda stamps: stamps[(stamps >= first) & (stamps <= last)]  # noqa: E731

    def expect(topic, writer, reader, required, why):
        if reader not in reports:
            problems.append(f"{reader} left no report: what it received on {topic} is unknown")
            return
        got = _stamps(reports[reader], "received", topic)
        missing = _missing(required, got)
        rows.append((topic, writer, len(required), reader, len(required) - len(missing),
                     len(missing)))
        if len(missing):
            shown = ", ".join(f"{(s - first) / 1e9:.6g} s" for s in missing[:SHOWN_STAMPS])
            problems.append(f"{topic}: {reader} is missing {len(missing)} of {len(required)} "
                            f"{why} (first at {shown} into the run)")

    controller = facts.controller_node
    observers = [o for o in OBSERVERS if o != "recorder" or facts.recorder]
    for node in sorted(facts.respawned):
        warnings.append(f"{node} was restarted mid-run (--respawn): what its killed process "
                        "received is not known, what it sent is judged by its readers")
    # a controller of the user's own writes no report: judged by its readers, as a
    # restarted one (ours without a report is a failure: expect() names it)
    foreign = facts.foreign_controller and controller not in reports
    command_readers = [facts.converter_node] + observers
    if foreign:
        warnings.append(f"{controller} is not one of the rig's nodes and left no report: what "
                        "it received is not known; its commands are judged by what their "
                        f"readers ({', '.join(command_readers)}) got")
    by_readers = foreign or controller in facts.respawned
    # samples: to the controller and every observer
    for reader in ("rig_monitor",) + (("recorder",) if facts.recorder else ()) + (
            () if by_readers else (controller,)):
        expect(ENCODERS, facts.plant_node, reader, samples, "samples")
    # commands: one per sample, to the converter and the observers
    commands = _stamps(reports.get(controller), "published", TORQUE_COMMAND)
    if controller in facts.respawned:
        commands = np.union1d(commands, _stamps(reports.get(facts.converter_node), "received",
                                                TORQUE_COMMAND))
    if foreign:
        for reader in command_readers:
            commands = np.union1d(commands, _stamps(reports.get(reader), "received",
                                                    TORQUE_COMMAND))
    unanswered = _missing(samples, commands)
    if controller in reports and len(unanswered):
        problems.append(f"{TORQUE_COMMAND}: {controller} answered {len(samples) - len(unanswered)}"
                        f" of {len(samples)} samples")
    elif foreign and len(unanswered):
        # (the bridge's last sample is not answered for the run: see to_converter)
        unanswered = unanswered if facts.plant == "sim" else unanswered[unanswered < last]
        if len(unanswered):
            shown = ", ".join(f"sample {(s - first) // h} ({(s - first) / 1e9:.6g} s)"
                              for s in unanswered[:SHOWN_STAMPS])
            problems.append(f"{TORQUE_COMMAND}: no reader got a command of {controller} for "
                            f"{len(unanswered)} of {len(samples)} samples (first: {shown})")
    answered = np.intersect1d(samples, commands)
    # (the bridge stops with its last sample: the command made from it is not for the run)
    to_converter = answered if facts.plant == "sim" else answered[answered < last]
    if facts.converter_node not in facts.respawned:
        expect(TORQUE_COMMAND, controller, facts.converter_node, to_converter, "commands")
    for reader in observers:
        expect(TORQUE_COMMAND, controller, reader, in_run(commands), "commands")
    # motor torques: those the plant applies, and every one of the run to the observers
    torques = in_run(_stamps(reports.get(facts.converter_node), "published", MOTOR_TORQUE))
    if facts.converter_node in facts.respawned:
        torques = np.union1d(torques, in_run(_stamps(plant, "received", MOTOR_TORQUE)))
    if facts.plant == "sim":
        if facts.time_mode == "lockstep":
            needed = samples
        else:  # (the converter holds the open-loop torque for the first delay by itself;
            # a sample's step takes the torque of the one before)
            needed = samples[(samples >= first + d * h) & (samples <= last - h)]
        expect(MOTOR_TORQUE, facts.converter_node, facts.plant_node, needed, "motor torques")
    if facts.observer and not by_readers:
        needed = torques[torques < last] if facts.time_mode == "lockstep" else np.zeros(0, int)
        expect(MOTOR_TORQUE, facts.converter_node, controller, needed, "motor torques")
    for reader in observers:
        expect(MOTOR_TORQUE, facts.converter_node, reader, torques, "motor torques")
    # what only the recorder reads
    if facts.recorder:
        for topic, writer in ((BIT_LOAD, facts.plant_node), (CONTROLLER_STATE, controller),
                              (BIT_ESTIMATE, controller), (CLOCK, facts.plant_node),
                              (PARAMETER_CHANGES, controller)):
            sent = in_run(_stamps(reports.get(writer), "published", topic))
            if len(sent):
                expect(topic, writer, "recorder", sent, "messages")
        # lockstep: log times are the stamps, written in their order (rig_bag record
        # --log-time stamp), so that a replay plays them at the rig's own pace
        late = reports.get("recorder", {}).get("written_out_of_order", 0)
        if facts.time_mode == "lockstep" and late:
            problems.append(f"the bag: the recorder wrote {late} message(s) behind a later "
                            "log time (a replay in file order would play them late)")
    # rejected input: another writer on a run's topic, or a bad value
    for node, report in sorted(reports.items()):
        for topic, count in sorted(report.get("rejected_writer", {}).items()):
            if count:
                names = ", ".join(report.get("foreign_writers", {}).get(topic, [])) or \
                    "a second writer of the run's node"
                problems.append(f"{topic}: {node} rejected {count} message(s) from a writer "
                                f"outside this run ({names})")
        for topic, count in sorted(report.get("second_writers", {}).items()):
            if count:
                problems.append(f"{topic}: {node} found {count} second writer(s) of the run's "
                                "node alive beside its own (another run on this ROS domain?)")
        for topic, count in sorted(report.get("rejected_values", {}).items()):
            if count:
                first_one = report.get("first_rejected", {}).get(topic)
                problems.append(f"{topic}: {node} rejected {count} message(s) with a bad value"
                                + (f" (the first: {first_one})" if first_one else ""))
        if report.get("failure"):
            problems.insert(0, f"{node}: {report['failure']}")
        repeats = report.get("repeated_commands", 0)
        if repeats:
            warnings.append(f"{TORQUE_COMMAND}: {node} got {repeats} identical repeat(s) of a "
                            "command it had (a controller answering a sample published again "
                            "to a new reader): ignored, harmless")
        # a second, different command for a sample; realtime: a command after its
        # sample's interval. The controller's doing, unless the plant itself was late
        # (realtime, late ticks: its samples went out late, smc_controller_node then
        # commands the open-loop torque on its own and answers the late samples late)
        excused = facts.time_mode == "realtime" and plant.get("late_ticks", 0) > 0
        judged = warnings if excused else problems
        why = (f" ({facts.plant_node} itself was late {plant.get('late_ticks')} tick(s): not "
               "judged)" if excused else "")
        second = report.get("second_commands", 0)
        if second:
            judged.append(f"{TORQUE_COMMAND}: {node} rejected {second} second command(s) for a "
                          "sample that had its command, with another torque (the first: "
                          f"{report.get('first_second_command')}){why}")
        late = report.get("late_commands", 0)
        if late:
            judged.append(f"{TORQUE_COMMAND}: {node} got {late} command(s) after the sample "
                          f"interval they were for (the first: {report.get('first_late_command')})"
                          f"{why}")
        for name in report.get("foreign_nodes", []):
            warnings.append(f"a node outside this run is on its ROS domain: {name}")
    return {"complete": not problems, "problems": problems, "warnings": warnings, "topics": rows,
            "restarts": facts.restarts}


def table(result):
    """The per-topic rows as text."""
    lines = [f"{'topic':<22} {'from':<20} {'to':<20} {'expected':>8} {'got':>8} {'missing':>8}"]
    for topic, writer, sent, reader, got, missing in result["topics"]:
        lines.append(f"{topic:<22} {writer:<20} {reader:<20} {sent:>8} {got:>8} {missing:>8}")
    return "\n".join(lines)


def load_reports(paths):
    """{node: report} from report files (a file that is not there, or that a node
    killed while writing it left unreadable, is left out: the check then names that
    node's report as missing)."""
    reports = {}
    for path in paths:
        try:
            with open(path) as f:
                report = json.load(f)
        except (FileNotFoundError, ValueError):  # (JSONDecodeError, UnicodeDecodeError)
            continue
        if not isinstance(report, dict):
            continue
        reports[report.get("node", str(path))] = report
    return reports
