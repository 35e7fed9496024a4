"""Shared test helpers. `make test` runs pytest inside scripts/env.sh's environment."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))  # the independent scipy reference lives there


def rigctl(*args, check=True, timeout=300):
    """Run the installed rigctl; returns the CompletedProcess."""
    result = subprocess.run(["rigctl", *map(str, args)], capture_output=True, text=True,
                            timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f"rigctl {' '.join(map(str, args))} exited {result.returncode}:\n"
                             f"{result.stderr}")
    return result


def rigctl_json(*args):
    return json.loads(rigctl(*args, "--json").stdout)


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session", autouse=True)
def _environment():
    if "RIG_ROOT" not in os.environ:
        pytest.exit("run the tests with `make test` (or after `source scripts/env.sh`)", 2)
