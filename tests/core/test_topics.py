"""The topic contract has one home (rig_core.topics): every other source names a topic
through it, and run_rig.sh gets its graph's readers, writers and recorded topics from
it (rig_topics)."""

import re
import subprocess

import pytest

from helpers import ROOT
from rig_core import topics

# Sources that may name a topic only through rig_core.topics: every tracked file but
# the tests, the docs and the recorded reference outputs.
SKIPPED = ("tests/", "bags/", "ros2_ws/")
SKIPPED_SUFFIXES = (".md", ".png", ".mcap", ".csv", ".json")


def sources():
    names = subprocess.run(["git", "-C", str(ROOT), "ls-files"], capture_output=True,
                           text=True, check=True).stdout.split()
    return [n for n in names if not n.startswith(SKIPPED) and not n.endswith(SKIPPED_SUFFIXES)]


def without_comments(path, text):
    """Code and values only: comments of shell, YAML and Python go (prose may name a
    topic; a value may not)."""
    if path.endswith((".sh", ".yaml", ".yml", ".cfg")) or "/" not in path:
        return "\n".join(re.sub(r"(^|\s)#.*$", "", line) for line in text.split("\n"))
    return text


def literal_places(topic):
    """(file, line) of each place a source spells ``topic`` as a value: a quoted
    string in Python, any mention outside comments in shell and YAML."""
    places = []
    quoted = re.compile(rf"""(["']){re.escape(topic)}\1""")
    bare = re.compile(rf"{re.escape(topic)}(?![\w/])")
    for name in sources():
        path = ROOT / name
        try:
            text = path.read_text()
        except (UnicodeDecodeError, IsADirectoryError, FileNotFoundError):
            continue
        pattern = quoted if name.endswith(".py") else bare
        for number, line in enumerate(without_comments(name, text).split("\n"), 1):
            if pattern.search(line):
                places.append((name, number))
    return places


@pytest.mark.parametrize("topic", sorted(topics.TYPES))
def test_each_topic_is_spelled_once_in_the_sources(topic):
    places = literal_places(topic)
    assert [name for name, _ in places] == ["rig_core/rig_core/topics.py"], places


def test_the_check_finds_a_topic_spelled_outside_its_home(tmp_path, monkeypatch):
    # the same scan, over a tree with one stray spelling in a script, finds it
    (tmp_path / "scripts").mkdir()
    (tmp_path / "scripts" / "x.sh").write_text("# /rig/encoders in a comment is prose\n"
                                               "topics=(/rig/encoders)\n")
    monkeypatch.setattr("test_topics.ROOT", tmp_path)
    monkeypatch.setattr("test_topics.sources", lambda: ["scripts/x.sh"])
    assert literal_places(topics.ENCODERS) == [("scripts/x.sh", 2)]


# run_rig.sh's graph as its shell arithmetic had it before rig_topics (readers: the loop's
# consumer + rig_monitor + the recorder; /clock twice for the recorder)
BEFORE = {
    ("sim", "lockstep", False, False):
        "/rig/encoders=2,/rig/torque_command=2,/rig/motor_torque=2,/rig/bit_load=0,"
        "/rig/controller_state=0,/clock=0,/rig/bit_estimate=0",
    ("sim", "lockstep", True, True):
        "/rig/encoders=3,/rig/torque_command=3,/rig/motor_torque=4,/rig/bit_load=1,"
        "/rig/controller_state=1,/clock=2,/rig/bit_estimate=1",
    ("daq", "realtime", True, False):
        "/rig/encoders=3,/rig/torque_command=3,/rig/motor_torque=2,/rig/bit_load=1,"
        "/rig/controller_state=1,/clock=2,/rig/bit_estimate=1",
}


@pytest.mark.parametrize("graph", sorted(BEFORE))
def test_the_graphs_readers_are_those_run_rig_sh_counted(graph):
    assert topics.setting(topics.run_graph(*graph)["readers"]) == BEFORE[graph]


def test_rig_topics_prints_what_the_shell_evaluates():
    script = ("eval \"$(python3 -m rig_core.topics --plant daq --mode lockstep --recorder)\"; "
              "read -r -a t <<<\"$recorded_topics\"; "
              "printf '%s\\n' \"$writers\" \"$run_nodes\" \"${#t[@]}\" \"${t[-1]}\"")
    out = subprocess.run(["bash", "-c", script], capture_output=True, text=True, check=True,
                         cwd=ROOT).stdout.split("\n")
    assert out[0] == ("/rig/encoders=daq_bridge_node,/rig/torque_command=smc_controller_node,"
                      "/rig/motor_torque=daq_bridge_node,/clock=daq_bridge_node,"
                      "/rig/controller_state=smc_controller_node")
    assert out[1] == "rig_monitor,smc_controller_node,daq_bridge_node,rig_bag_recorder"
    # the rig's five, the controller's parameter changes, the bridge's /diagnostics,
    # /clock in lockstep
    assert out[2:4] == ["8", "/clock"]


def test_rig_topics_in_a_namespace_records_under_it():
    script = ("eval \"$(python3 -m rig_core.topics --recorder --namespace rig2/)\"; "
              "printf '%s\\n' \"$writers\" \"$recorded_topics\" \"$recorder_clock_remap\"")
    out = subprocess.run(["bash", "-c", script], capture_output=True, text=True, check=True,
                         cwd=ROOT).stdout.split("\n")
    # the settings keep the contract's names (each node resolves them in its namespace)
    assert out[0].startswith("/rig/encoders=rig_sim_node,")
    assert out[1].split() == [f"/rig2{t}" for t in topics.run_graph(recorder=True)["recorded"]]
    assert out[2] == "/clock:=/rig2/clock"


def test_namespaced_names_resolve_and_come_back():
    assert topics.in_namespace(topics.ENCODERS, "/") == topics.ENCODERS
    assert topics.in_namespace(topics.ENCODERS, "rig2/") == "/rig2" + topics.ENCODERS
    assert topics.in_namespace("rig_sim_node", "/a/b") == "/a/b/rig_sim_node"
    assert topics.contract_name("/rig2" + topics.ENCODERS, "/rig2") == topics.ENCODERS
    assert topics.contract_name("/other" + topics.ENCODERS, "/rig2") == "/other" + topics.ENCODERS
    assert topics.bag_namespace(["/rig2" + topics.ENCODERS, "/rig2/clock"]) == "/rig2"
    assert topics.bag_namespace([topics.ENCODERS]) == "/"
    assert topics.bag_namespace(["/diagnostics"]) is None
    with pytest.raises(ValueError, match="2 rigs"):
        topics.bag_namespace([topics.ENCODERS, "/rig2" + topics.ENCODERS])
    assert topics.valid_namespace("/rig2/a_b") and not topics.valid_namespace("/2rig")


def test_the_controllers_node_name_is_a_parameter_of_the_graph():
    graph = topics.run_graph("sim", "lockstep", controller_node="my_controller")
    assert graph["writers"][topics.TORQUE_COMMAND] == "my_controller"
    assert graph["writers"][topics.CONTROLLER_STATE] == "my_controller"
    assert "my_controller" in graph["nodes"] and topics.CONTROLLER_NODE not in graph["nodes"]
    # the readers do not depend on who controls
    assert graph["readers"] == topics.run_graph("sim", "lockstep")["readers"]
    with pytest.raises(ValueError, match="not a ROS node name"):
        topics.run_graph(controller_node="my-controller")
    out = subprocess.run(["python3", "-m", "rig_core.topics", "--controller-node", "2bad"],
                         capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 2 and "--controller-node '2bad': not a ROS node name" in out.stderr
