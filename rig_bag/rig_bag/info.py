"""rig_bag info BAG [-s mcap] [-t]: duration, start, size, and count and type per
topic (ros2 bag info's options; -t only the topic names).

Every chunk is read (its CRC checked) and every message decoded with its schema: the
counts are of the messages that can be used, and whatever is wrong is said (exit 3)."""

import argparse
import datetime
import json
import sys

from rig_core.boundary import user_boundary
from rig_core.bag import BagError, info, report_damage

from . import ros2bag_args as r2
from .selection import is_service_event


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="rig_bag info", description=__doc__)
    parser.add_argument("bag_path", help="bag to open: a rosbag2 directory or a .mcap file")
    r2.add_storage_argument(parser, default="")
    parser.add_argument("-t", "--topic-name", action="store_true",
                        help="only the topic names (not those of service events)")
    refused = parser.add_argument_group("ros2 bag info options that rig_bag refuses")
    r2.refuse(refused, "-v", "--verbose", takes_value=False,
              why="no service request/response accounting: rig_bag records topics")
    parser.add_argument("--json", action="store_true", help="rig_bag's own: the summary as JSON")
    args = parser.parse_args(argv)
    r2.check_storage(parser, args.storage)
    return args


@user_boundary("info")
def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    damage = []
    try:
        summary = info(args.bag_path, damage=damage)
    except (BagError, OSError) as exc:
        print(f"info: error: {exc}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(summary))
        return report_damage("info", damage)
    if args.topic_name:
        for name, topic in summary["topics"].items():
            if not is_service_event(name, topic["type"]):
                print(name)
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
