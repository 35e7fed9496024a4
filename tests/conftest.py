"""Shared fixtures. `make test` runs pytest inside scripts/env.sh's environment."""

import inspect
import os
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
sys.path.insert(0, str(TESTS))                   # helpers, graph_helpers
sys.path.insert(0, str(TESTS.parent / "bench"))  # the independent scipy reference

from graph_helpers import new_domain_id  # noqa: E402
from helpers import ROOT  # noqa: E402


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session", autouse=True)
def _environment():
    if "RIG_ROOT" not in os.environ:
        pytest.exit("run the tests with `make test` (or after `source scripts/env.sh`)", 2)


@pytest.fixture
def ros_env(monkeypatch):
    """A ROS domain of the test's own, localhost-only discovery."""
    domain = str(new_domain_id())
    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    return dict(os.environ)


# Tests that must have the machine to themselves (make test runs them after the rest,
# one at a time; the rest on two pytest-xdist workers): realtime runs (their schedule
# and latencies are what they check), busy-loop runs, the realtime bridge, and runs
# that pick their own ROS domain (another worker's test may hold its domain unlocked
# while its run starts), and runs with a controller of the user's own (its keep-last
# writer loses what a starved observer did not take in time: 105 of 1001 commands at
# rig_monitor with another graph test beside it; the run says so, exit 3). Found by
# the test's source, so a new realtime test is serial without anyone remembering to
# mark it; @pytest.mark.serial marks one by hand.
SERIAL_WORDS = ("realtime", "two_busy_loops", '!= "ROS_DOMAIN_ID"', "--controller-cmd",
                '"--controller"', "controller_cmd(")
SERIAL_MODULES = ("test_bridge_node.py",)


def pytest_collection_modifyitems(config, items):
    for item in items:
        function = getattr(item, "function", None)
        source = inspect.getsource(function) if function is not None else ""
        graph = "ros_env" in getattr(item, "fixturenames", ())
        if item.path.name in SERIAL_MODULES or (
                graph and any(word in source for word in SERIAL_WORDS)):
            item.add_marker(pytest.mark.serial)
