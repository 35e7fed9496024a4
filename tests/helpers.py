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


def renamed_bag_copy(good_bag, tmp_path, name="damaged_bag"):
    """A copy of a one-file bag directory under a new name: (bag, its .mcap file)."""
    import shutil
    bag = tmp_path / name
    shutil.copytree(good_bag, bag)
    old = next(bag.glob("*_0.mcap"))
    mcap = bag / f"{name}_0.mcap"
    old.rename(mcap)
    meta = bag / "metadata.yaml"
    meta.write_text(meta.read_text().replace(old.name, mcap.name))
    return bag, mcap
