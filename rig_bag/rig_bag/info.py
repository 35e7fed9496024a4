"""rig_bag info BAG: duration, start, size, and count and type per topic.

Every chunk is read (its CRC checked) and every message decoded with its schema: the
counts are of the messages that can be used, and whatever is wrong is said (exit 3)."""

import argparse
import datetime
import json
import sys

from rig_core.boundary import user_boundary
from rig_core.bag import BagError, info, report_damage


@user_boundary("info")
def main(argv=None):
    parser = argparse.ArgumentParser(prog="rig_bag info", description=__doc__)
    parser.add_argument("bag", help="rosbag2 directory or .mcap file")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    damage = []
    try:
        summary = info(args.bag, damage=damage)
    except (BagError, OSError) as exc:
        print(f"info: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary))
        return report_damage("info", damage)
    start = summary["start_ns"]
    started = "-" if start is None else (
        f"{datetime.datetime.fromtimestamp(start / 1e9, datetime.timezone.utc).isoformat()} "
        f"({start / 1e9:.9f} s)")
    print(f"Files:      {', '.join(summary['files'])}")
    print(f"Size:       {summary['size_bytes'] / 1e6:.3f} MB")
    print(f"Duration:   {summary['duration_s']:.9f} s")
    print(f"Start:      {started}")
    print(f"Messages:   {summary['message_count']}")
    print("Topics:")
    for name, topic in summary["topics"].items():
        print(f"  {name:<28} {topic['type']:<32} {topic['count']:>9}")
    for key, value in summary["run"].items():
        first_line = value.splitlines()[0] if value else ""
        print(f"Run {key}: {first_line}" + (" ..." if "\n" in value else ""))
    return report_damage("info", damage)


if __name__ == "__main__":
    sys.exit(main())
