"""ros2 run rig_bag record: record topics into a rosbag2-compatible MCAP bag.

Raw (CDR) subscriptions, written as received: nothing is decoded or re-encoded.
Topics are found by discovery (polled) and subscribed with rosbag2's QoS rule.
log_time is the receive time (ROS time: /clock with --use-sim-time, and then
nothing is written before the first /clock), publish_time the header stamp of
messages that have one. With --log-time stamp (run_rig.sh, lockstep) log_time is the
rig's sim-time stamp instead, and messages are written in its order (see
stamp_order): a player then replays the topics in step. SIGINT or SIGTERM closes the
bag completely.

--best-effort subscribes best-effort (run_rig.sh, realtime): the recorder is then an
observer that can never hold the control loop back; what it misses is counted by the
run's check from --report (the stamps written per topic) and said in the bag's
metadata (custom_data run_integrity).
"""

import argparse
import importlib
import json
import signal
import sys
import time

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.parameter import Parameter

from rig_core.bag import BagError, BagWriter, TopicInfo
from rig_core.boundary import user_boundary
from rig_core.integrity import stamp_runs
from rig_core.topics import CLOCK
from rig_ros import contract
from rig_ros.diagnostics import Diagnostics
from rig_ros.inbox import Inbox
from rig_ros.node_main import shutdown, watch_run_script

from . import qos as bag_qos
from .msgdefs import complete_definition
from .stamp_order import StampOrder

DISCOVERY_PERIOD_S = 0.1
DIAGNOSTICS_PERIOD_S = 1.0  # wall s between /diagnostics messages
# --log-time stamp: a message is written at the latest once it is this much sim time
# behind the newest stamp (a topic that stopped must not hold the others in memory:
# at h = 1 ms, 30 s are ~200,000 messages, ~20 MB; a lagging topic is seconds behind).
STAMP_ORDER_WINDOW_NS = 30_000_000_000


def split_ros_args(argv):
    """(our arguments, [program, --ros-args ...]): what follows --ros-args is ROS's.

    (rclpy's remove_ros_args would also take our --remap OLD:=NEW values for ROS's
    old-style remap rules.)"""
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[1:i], [argv[0]] + argv[i:]
    return argv[1:], [argv[0]]


def message_class(type_name):
    package, namespace, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)


def has_header(msg_class):
    fields = msg_class.get_fields_and_field_types()
    return bool(fields) and next(iter(fields.values())) == "std_msgs/Header"


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="ros2 run rig_bag record", description=__doc__)
    parser.add_argument("-o", "--output", required=True, metavar="DIR",
                        help="bag directory to create (must not exist or be empty)")
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--topics", nargs="+", metavar="T", help="topics to record")
    which.add_argument("--all", action="store_true", help="every topic discovered")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="log times from /clock; nothing is written before the first /clock")
    parser.add_argument("--log-time", choices=("receive", "stamp"), default="receive",
                        help="receive: log times are receive times (rosbag2's); stamp: the "
                             "rig's sim-time stamps, written in their order (lockstep)")
    parser.add_argument("--max-duration", type=float, metavar="S",
                        help="split into a new file after S seconds (of log time) per file")
    parser.add_argument("--max-size", type=int, metavar="BYTES",
                        help="split into a new file once a file reaches BYTES")
    parser.add_argument("--compression", choices=("zstd", "none"), default="zstd",
                        help="MCAP chunk compression (default zstd)")
    parser.add_argument("--custom", action="append", default=[], metavar="KEY=VALUE",
                        help="an entry of custom_data (and the 'rig' MCAP metadata record)")
    parser.add_argument("--custom-file", action="append", default=[], metavar="KEY=PATH",
                        help="an entry of custom_data holding a file's text")
    parser.add_argument("--best-effort", action="store_true",
                        help="subscribe best-effort: never hold a writer back (losses counted)")
    parser.add_argument("--report", metavar="FILE",
                        help="at the end, write the stamps recorded per topic (JSON) here")
    args = parser.parse_args(argv)
    if args.max_duration is not None and not args.max_duration > 0:  # (NaN too)
        parser.error(f"--max-duration {args.max_duration:g}: must be > 0 s")
    if args.max_size is not None and args.max_size < 1:
        parser.error(f"--max-size {args.max_size}: must be >= 1 byte")
    custom = {}
    for item in args.custom:
        key, sep, value = item.partition("=")
        if not sep:
            parser.error(f"--custom {item!r}: expected KEY=VALUE")
        custom[key] = value
    for item in args.custom_file:
        key, sep, path = item.partition("=")
        if not sep:
            parser.error(f"--custom-file {item!r}: expected KEY=PATH")
        try:
            with open(path) as f:
                custom[key] = f.read()
        except OSError as exc:
            parser.error(f"--custom-file {item!r}: {exc.strerror}")
    args.custom_data = custom
    return args


class Recorder(Node):
    def __init__(self, args):
        overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if args.use_sim_time \
            else []
        super().__init__("rig_bag_recorder", parameter_overrides=overrides)
        self.args = args
        self.writer = BagWriter(
            args.output, compression=args.compression,
            split_duration_ns=int(args.max_duration * 1e9) if args.max_duration else None,
            split_size_bytes=args.max_size, custom_data=args.custom_data)
        self.inbox = Inbox(self)  # after use_sim_time: it takes over /clock too
        self.diagnostics = Diagnostics(self, self.inbox, self.status, DIAGNOSTICS_PERIOD_S)
        self.clock_started = not args.use_sim_time
        if args.use_sim_time:
            self.inbox.tap(CLOCK, self.on_clock)
        self.recorded = {}        # topic -> has a header
        self.stamps = {}          # stamped topic -> the stamps written
        self.before_clock = 0
        self.order = (StampOrder(STAMP_ORDER_WINDOW_NS, {
            t for t in args.topics or () if self.stamped(t)}) if args.log_time == "stamp" else None)
        self.next_discovery = 0.0
        self.stopping = False

    def status(self):
        values = {"bag": self.args.output, "unflushed_messages": self.writer.unflushed,
                  **{f"recorded {t.name}": t.message_count for t in self.writer.topics.values()}}
        return "ok", "recording", values

    def stamped(self, topic):
        """Does a message of ``topic`` carry a sample instant? (the rig's topics and its
        clock, in the recorder's namespace: run_rig.sh --namespace)"""
        return self.inbox.contract_name(topic) in contract.STAMPED_TOPICS

    def wanted(self, topic):
        return self.args.all or topic in self.args.topics

    def discover(self):
        for topic, types in self.get_topic_names_and_types():
            if topic in self.recorded or not self.wanted(topic):
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            type_name = types[0]
            try:
                msg_class = message_class(type_name)
                definition = complete_definition(type_name)
            except (ImportError, AttributeError, OSError, ValueError) as exc:
                self.get_logger().error(f"cannot record {topic} ({type_name}): {exc}",
                                        once=True)
                continue
            offered = [p.qos_profile for p in publishers]
            if self.stamped(topic):
                self.stamps[topic] = set()
            qos = (contract.observer_qos() if self.args.best_effort
                   else bag_qos.subscription_for(offered))
            self.writer.add_topic(TopicInfo(
                name=topic, type=type_name,
                offered_qos_profiles=[bag_qos.to_dict(q) for q in offered],
                type_description_hash=bag_qos.type_hash_string(publishers[0].topic_type_hash),
                definition=definition))
            self.recorded[topic] = has_header(msg_class)
            self.inbox.subscribe(msg_class, topic, lambda data, t=topic: self.record(t, data),
                                 qos, raw=True)
            self.get_logger().info(f"recording {topic} ({type_name})")

    def on_clock(self, _):
        self.clock_started = True

    def record(self, topic, data):
        # the leading stamp (header.stamp, or /clock's value), read once per message
        stamp = contract.raw_stamp(data) if self.recorded[topic] or self.stamped(topic) \
            else None
        stamps = self.stamps.get(topic)
        if stamps is not None:  # (written now, or held and written at the latest at close)
            if self.order is not None or self.clock_started:
                stamps.add(stamp)
        if self.order is not None:
            self.order.add(topic, data, stamp if self.stamped(topic) else None)
            for message in self.order.ready():
                self.writer.write(*message)
            return
        if not self.clock_started:
            self.before_clock += 1  # no /clock yet: no time to log it at
            return
        # ROS time is the system clock unless sim time (time_ns costs 20x less)
        now = self.get_clock().now().nanoseconds if self.args.use_sim_time else time.time_ns()
        self.writer.write(topic, data, now,
                          stamp if self.recorded[topic] and stamp is not None else now)

    def run(self):
        while self.inbox.ok() and not self.stopping:
            if time.monotonic() >= self.next_discovery:
                self.next_discovery = time.monotonic() + DISCOVERY_PERIOD_S
                self.discover()
            self.inbox.spin_once(DISCOVERY_PERIOD_S)
            self.writer.flush_if_due()
            self.diagnostics.tick()
        while self.inbox.drain():  # everything that arrived before the signal
            pass

    def stop(self, *_):
        self.stopping = True

    def report(self):
        """The stamps written per topic, as run_rig.sh's check reads them (by the
        contract's names: those of a rig in our namespace without it)."""
        return {"node": "recorder", "received_stamps": {self.inbox.contract_name(t): stamp_runs(s)
                                                        for t, s in self.stamps.items()},
                "recorded": {t.name: t.message_count for t in self.writer.topics.values()},
                "written_out_of_order": self.order.late if self.order is not None else 0}

    def close(self):
        if self.order is not None:
            for message in self.order.ready(everything=True):
                self.writer.write(*message)
            if self.order.late:
                self.get_logger().warning(
                    f"{self.order.late} messages came more than "
                    f"{STAMP_ORDER_WINDOW_NS / 1e9:g} s of sim time behind the others: written "
                    "out of log-time order")
        self.writer.close()
        if self.args.report:
            with open(self.args.report, "w") as f:
                json.dump(self.report(), f)
        counts = {t.name: t.message_count for t in self.writer.topics.values()}
        self.get_logger().info(f"closed {self.args.output}: {counts}"
                               + (f"; {self.before_clock} before the first /clock"
                                  if self.before_clock else ""))


@user_boundary("record")
def main(argv=None):
    ours, ros = split_ros_args(sys.argv if argv is None else argv)
    args = parse_args(ours)
    # Our own SIGINT/SIGTERM handling: stop taking, drain what came, close the bag,
    # and only then shut the context down.
    rclpy.init(args=ros, signal_handler_options=SignalHandlerOptions.NO)
    try:
        recorder = Recorder(args)
    except (BagError, OSError) as exc:  # (an output folder that cannot be made)
        print(f"record: error: {args.output}: {getattr(exc, 'strerror', None) or exc}",
              file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    signal.signal(signal.SIGINT, recorder.stop)
    signal.signal(signal.SIGTERM, recorder.stop)
    watch_run_script(recorder.stop, "record")
    try:
        recorder.run()
    finally:
        recorder.close()
        recorder.inbox.close()
        recorder.destroy_node()
        shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
