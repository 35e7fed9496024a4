"""ros2 bag's (jazzy) command-line vocabulary, for rig_bag record, play and info.

rosbag2 is not installable here, so rig_bag takes ros2 bag's options: the spellings,
short forms, defaults and checks of ros2bag/verb/{record,play,info}.py and
ros2bag/api/__init__.py on rosbag2's jazzy branch. An option of ros2 bag's that
rig_bag does not carry out is refused by name (refuse()), never ignored.
"""

import argparse
import datetime
from argparse import ArgumentTypeError

STORAGE_ID = "mcap"                          # what rig_bag writes and reads
ROSBAG2_STORAGE_IDS = ("mcap", "sqlite3")    # rosbag2's storage plugins
SERIALIZATION_FORMATS = ("cdr",)             # what rig_bag records (as received)
LOG_LEVELS = ("debug", "info", "warn", "error", "fatal")
# rosbag2_storage_mcap's get_minimum_split_file_size()
MCAP_MIN_SPLIT_SIZE_BYTES = 1024
DEFAULT_NAME_FORMAT = "rosbag2_%Y_%m_%d-%H_%M_%S"  # ros2 bag record without -o


def default_output_name(now=None):
    """ros2 bag record's folder name when -o is not given (local time)."""
    return (now or datetime.datetime.now()).strftime(DEFAULT_NAME_FORMAT)


# ---- ros2bag.api's argparse types (same messages)

def check_positive_float(value):
    try:
        fvalue = float(value)
    except ValueError:
        raise ArgumentTypeError(f"{value} is not the valid type (float)") from None
    if not fvalue > 0.0:  # (NaN too)
        raise ArgumentTypeError(f"{value} is not in the valid range (> 0.0)")
    return fvalue


def check_not_negative_float(value):
    try:
        fvalue = float(value)
    except ValueError:
        raise ArgumentTypeError(f"{value} is not the valid type (float)") from None
    if not fvalue >= 0.0:
        raise ArgumentTypeError(f"Value {value} is less than zero.")
    return fvalue


def check_not_negative_int(value):
    try:
        ivalue = int(value)
    except ValueError:
        raise ArgumentTypeError(f"{value} is not the valid type (int)") from None
    if ivalue < 0:
        raise ArgumentTypeError(f"Value {value} is less than zero.")
    return ivalue


def positive_float(value):
    """ros2bag/verb/play.py's (argparse says "invalid positive_float value")."""
    fvalue = float(value)
    if not fvalue > 0:
        raise ValueError(f"Value {fvalue} is less than or equal to zero.")
    return fvalue


# ---- what is refused

class _Refused(argparse.Action):
    def __init__(self, option_strings, dest, why="", **kwargs):
        super().__init__(option_strings, dest, **kwargs)
        self.why = why

    def __call__(self, parser, namespace, values, option_string=None):
        parser.error(f"{option_string}: ros2 bag's option is not implemented by "
                     f"{parser.prog} ({self.why})")


def refuse(group, *flags, why, takes_value=True):
    """Add ros2 bag options that rig_bag does not carry out: given, they are an error
    naming the option and why."""
    group.add_argument(*flags, action=_Refused, why=why, nargs="*" if takes_value else 0,
                       default=argparse.SUPPRESS, help=f"refused: {why}")


def add_storage_argument(parser, default):
    parser.add_argument("-s", "--storage", default=default, choices=ROSBAG2_STORAGE_IDS,
                        help=f"storage id: {STORAGE_ID} only (rig_bag reads and writes MCAP)"
                             + (f"; default {default}" if default else
                                "; by default detected"))


def expand_names(node, topics, option):
    """Topic names as ros2 bag takes them (rclcpp::expand_topic_or_service_name): a
    relative name is in the node's namespace, ~ its name. ValueError naming the
    option and the name for one that is not a topic name."""
    from rclpy.expand_topic_name import expand_topic_name
    expanded = []
    for topic in topics:
        try:
            expanded.append(expand_topic_name(topic, node.get_name(), node.get_namespace()))
        except ValueError as exc:
            why = str(exc).split(", at /")[0]  # (without rcl's source location)
            raise ValueError(f"{option} {topic!r}: not a topic name ({why})") from None
    return tuple(expanded)


def check_storage(parser, storage):
    if storage not in ("", STORAGE_ID):
        parser.error(f"-s/--storage {storage}: rig_bag reads and writes MCAP bags only "
                     f"(storage id {STORAGE_ID}); the {storage} plugin is not available")

