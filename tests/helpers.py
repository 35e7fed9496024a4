"""Helpers shared by the tests (imported as `helpers`; tests/ is on sys.path)."""

import json
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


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
