"""rig_bag recover BAG: repair a bag whose recorder was killed (or whose files were
damaged). Every message of every intact chunk is kept; each damaged file is
rewritten complete (the original kept as NAME.mcap.damaged); metadata.yaml is
rebuilt (also where it was damaged, or named a file that is missing). Prints what
was recovered and what was lost. Exit 0 when the bag is whole again, 2 when it
cannot be read at all (or is not an MCAP bag)."""

import argparse
import json
import sys

from rig_core.boundary import user_boundary
from rig_core.bag import BagError, recover


@user_boundary("recover")
def main(argv=None):
    parser = argparse.ArgumentParser(prog="rig_bag recover", description=__doc__)
    parser.add_argument("bag", help="rosbag2 directory")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        report = recover(args.bag)
    except (BagError, OSError) as exc:
        print(f"recover: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report))
        return 0
    for entry in report["files"]:
        last = entry["last_log_time_ns"]
        state = "intact" if entry["intact"] else "repaired"
        print(f"{entry['file']}: {state}, {entry['messages']} messages"
              + ("" if last is None else f" up to log time {last / 1e9:.6f} s"))
        for name, count in sorted(entry["per_topic"].items()):
            print(f"  {name:<28} {count:>9}")
        for problem in entry["lost"]:
            print(f"  lost: {problem}")
    for problem in report["metadata"]:  # (it is rebuilt from the files)
        print(problem)
    print(f"{args.bag}: {report['messages']} messages kept; metadata.yaml rebuilt")
    return 0


if __name__ == "__main__":
    sys.exit(main())
