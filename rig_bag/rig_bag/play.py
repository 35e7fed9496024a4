"""ros2 run rig_bag play BAG: replay a bag (a rosbag2 directory or a bare .mcap),
with ros2 bag play's (jazzy) options and defaults.

Messages are published as recorded (raw CDR), with each topic's recorded QoS (or
--qos-profile-overrides-path), in log-time order and paced by log time x --rate from
the bag's start (+ --start-offset). --clock [HZ] publishes the playback time on
/clock (and leaves the bag's /clock out). -p/--start-paused waits for ~/resume
(std_srvs/srv/Trigger, see rig_bag.controls) or the space bar.

rig_bag's own: --wait-for-readers N holds the start until every played topic has N
readers, so that nothing is published into the void; at the end the player waits
until every reader has acknowledged every message (30 s at most; rosbag2 waits only
with --wait-for-all-acked).
"""

import argparse
import sys
import threading
import time

import rclpy
import yaml
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from rig_core.bag import BagError, iter_raw, report_damage, topic_table
from rig_core.boundary import user_boundary
from rig_core.topics import CLOCK as CLOCK_TOPIC
from rig_ros.node_main import shutdown, wait_for_readers

from . import qos as bag_qos
from . import ros2bag_args as r2
from .controls import CURSOR_DOWN, CURSOR_UP, RATE_STEP, SPACE, KeyboardControls, \
    add_pause_services
from .playback import PlayerClock, PlayOptions, play
from .record import message_class, split_ros_args
from .selection import PlaySelection

NODE_NAME = "rig_bag_player"
# Wall seconds the player waits at the end for every reader's acknowledgement.
ACK_TIMEOUT_S = 30.0
CLOCK_DEFAULT_HZ = 40.0  # ros2 bag play --clock without a value
# rclcpp::ClockQoS, as rosbag2 publishes /clock
CLOCK_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)


def build_parser():
    parser = argparse.ArgumentParser(
        prog="rig_bag play", description=__doc__,
        usage="%(prog)s BAG [-r RATE] [-l] [--topics T ...] [-e REGEX] [-x REGEX] [--clock [HZ]] "
              "[options]  (--help: all)",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("bag_path", help="bag to open: a rosbag2 directory or a .mcap file")
    r2.add_storage_argument(parser, default="")
    parser.add_argument("--read-ahead-queue-size", type=int, default=1000,
                        help="no effect here: messages are read from the file as they are "
                             "played (said at start when set)")
    parser.add_argument("-r", "--rate", type=r2.check_positive_float, default=1.0,
                        help="rate at which to play back messages (> 0; default 1.0)")
    parser.add_argument("--topics", type=str, default=[], metavar="topic", nargs="+",
                        help="topics to play")
    parser.add_argument("-e", "--regex", default="",
                        help="play only the topics whose whole name matches this expression")
    parser.add_argument("-x", "--exclude-regex", default="",
                        help="leave out the topics whose whole name matches this expression")
    parser.add_argument("--exclude-topics", type=str, default=[], metavar="topic", nargs="+",
                        help="topics not to play")
    parser.add_argument("--qos-profile-overrides-path", metavar="FILE",
                        help="YAML of {topic: QoS profile} to publish those topics with")
    parser.add_argument("-l", "--loop", action="store_true",
                        help="play again from the start at the end, until stopped")
    parser.add_argument("--remap", "-m", default=[], nargs="+", metavar="OLD:=NEW",
                        help="remap topics (ROS remapping rules of the player node)")
    clock = parser.add_mutually_exclusive_group()
    clock.add_argument("--clock", type=r2.positive_float, nargs="?", const=CLOCK_DEFAULT_HZ,
                       default=0, metavar="HZ",
                       help=f"publish /clock at HZ (default {CLOCK_DEFAULT_HZ:g}) with the "
                            "playback time; the bag's /clock is not played")
    clock.add_argument("--clock-topics", type=str, default=[], nargs="+", metavar="topic",
                       help="publish /clock just before each message of these topics")
    clock.add_argument("--clock-topics-all", action="store_true",
                       help="publish /clock just before each message")
    parser.add_argument("-d", "--delay", type=r2.positive_float, default=0.0, metavar="S",
                        help="sleep S seconds before playing (each loop)")
    parser.add_argument("--playback-duration", type=float, default=-1.0, metavar="S",
                        help="play S seconds of the bag (< 0: to the end; default -1)")
    until = parser.add_mutually_exclusive_group()
    until.add_argument("--playback-until-sec", type=float, default=-1.0, metavar="T",
                       help="play until log time T (seconds since the epoch; < 0: off)")
    until.add_argument("--playback-until-nsec", type=int, default=-1, metavar="T",
                       help="play until log time T (nanoseconds since the epoch; < 0: off)")
    parser.add_argument("--disable-keyboard-controls", action="store_true",
                        help="no SPACE (pause/resume), CURSOR_UP/DOWN (rate +-10%%) keys")
    parser.add_argument("-p", "--start-paused", action="store_true",
                        help="start paused: ~/resume (std_srvs/srv/Trigger) or SPACE starts")
    parser.add_argument("--start-offset", type=r2.check_not_negative_float, default=0.0,
                        metavar="S", help="start S seconds into the bag")
    parser.add_argument("--wait-for-all-acked", type=r2.check_not_negative_int, default=-1,
                        metavar="TIMEOUT",
                        help="at the end, wait up to TIMEOUT ms (0: forever) for every reader "
                             f"to acknowledge every message (default: {ACK_TIMEOUT_S:g} s)")
    parser.add_argument("--disable-loan-message", action="store_true",
                        help="no effect: messages are never loaned here")
    parser.add_argument("--log-level", default="info", choices=r2.LOG_LEVELS,
                        help="logging level")
    refused = parser.add_argument_group("ros2 bag play options that rig_bag refuses")
    r2.refuse(refused, "--services", why="no service replay: rig_bag plays topics")
    r2.refuse(refused, "--exclude-services", why="no service replay: rig_bag plays topics")
    r2.refuse(refused, "--publish-service-requests", takes_value=False,
              why="no service replay: rig_bag plays topics")
    r2.refuse(refused, "--service-requests-source", why="no service replay: rig_bag plays topics")
    r2.refuse(refused, "--storage-config-file",
              why="no storage plugin configuration: rig_bag reads MCAP itself")
    ours = parser.add_argument_group("rig_bag's own")
    ours.add_argument("--wait-for-readers", type=int, default=0, metavar="N",
                      help="start once every played topic has N readers")
    return parser


def parse_args(argv):
    parser = build_parser()
    args = parser.parse_args(argv)
    r2.check_storage(parser, args.storage)
    if args.wait_for_readers < 0:
        parser.error(f"--wait-for-readers {args.wait_for_readers}: must be >= 0")
    for rule in args.remap:
        if ":=" not in rule:
            parser.error(f"--remap {rule!r}: expected OLD:=NEW")
    try:
        PlaySelection(regex=args.regex, exclude_regex=args.exclude_regex)
        args.qos_overrides = (bag_qos.load_overrides(args.qos_profile_overrides_path)
                              if args.qos_profile_overrides_path else {})
    except (ValueError, OSError) as exc:
        parser.error(f"{getattr(exc, 'filename', None) or ''}"
                     f"{': ' if getattr(exc, 'filename', None) else ''}"
                     f"{getattr(exc, 'strerror', None) or exc}")
    if args.playback_until_sec >= 0:
        args.playback_until_ns = int(args.playback_until_sec * 1e9)
    else:
        args.playback_until_ns = args.playback_until_nsec if args.playback_until_nsec >= 0 \
            else -1
    args.options = PlayOptions(rate=args.rate, loop=args.loop, delay_s=args.delay,
                               start_offset_s=args.start_offset,
                               playback_duration_s=args.playback_duration,
                               playback_until_ns=args.playback_until_ns,
                               start_paused=args.start_paused)
    return args


class Player(Node):
    def __init__(self, args):
        # ros2 bag play passes --remap to its node as ROS remapping rules
        cli_args = ["--ros-args"] + [item for rule in args.remap for item in ("--remap", rule)]
        super().__init__(NODE_NAME, cli_args=cli_args if args.remap else None)
        self.get_logger().set_level(getattr(rclpy.logging.LoggingSeverity,
                                            args.log_level.upper()))
        self.args = args
        self.stopping = False
        self.damage = []  # what a damaged bag lost (said once, at the end)
        self.clock_pub = None
        exclude = r2.expand_names(self, args.exclude_topics, "--exclude-topics")
        if args.clock or args.clock_topics or args.clock_topics_all:
            self.clock_pub = self.create_publisher(Clock, CLOCK_TOPIC.lstrip("/"), CLOCK_QOS)
        if args.clock:  # the bag's own /clock is left out (rosbag2 adds it to the excluded)
            exclude += r2.expand_names(self, [CLOCK_TOPIC.lstrip("/")], "--clock")
        self.selection = PlaySelection(topics=r2.expand_names(self, args.topics, "--topics"),
                                       regex=args.regex, exclude_regex=args.exclude_regex,
                                       exclude_topics=exclude)
        self.clock_triggers = set(r2.expand_names(self, args.clock_topics, "--clock-topics"))
        self.publishers_by_topic = {}
        for topic, (type_name, qos_yaml, _) in topic_table(args.bag_path, damage=[]).items():
            if not self.selection.allows(topic, type_name):
                continue
            if topic in args.qos_overrides:
                qos = args.qos_overrides[topic]
            else:
                profiles = yaml.safe_load(qos_yaml) if qos_yaml else None
                qos = bag_qos.from_dict(profiles[0] if profiles else {})
            self.publishers_by_topic[topic] = self.create_publisher(
                message_class(type_name), topic, qos)
        if not self.publishers_by_topic:
            raise BagError(f"{args.bag_path}: nothing to play with the topics asked")
        # the bag's start: its first log time, of every topic (rosbag2's starting_time)
        first = next(iter_raw(args.bag_path, damage=[]), None)
        self.bag_start_ns = first.log_time_ns if first is not None else 0
        self.clock = PlayerClock(self.bag_start_ns, rate=args.rate, paused=True)
        self.control_services = add_pause_services(
            self, self.clock.pause, self.clock.resume, lambda: self.clock.paused, "playback")
        if args.clock:
            self.create_timer(1.0 / args.clock, self.publish_clock)
        self.keys = None
        if not args.disable_keyboard_controls:
            self.keys = KeyboardControls(self.get_logger(), {
                SPACE: ("Pause/Resume", self.clock.toggle),
                CURSOR_UP: ("Increase Rate 10%", lambda: self.clock.set_rate(
                    self.clock.rate + RATE_STEP)),
                CURSOR_DOWN: ("Decrease Rate 10%", lambda: self.clock.set_rate(
                    self.clock.rate - RATE_STEP))})
        self.executor_ = SingleThreadedExecutor(context=self.context)
        self.executor_.add_node(self)
        self.thread = threading.Thread(target=self._serve, name="services", daemon=True)
        self.thread.start()

    def _serve(self):
        try:
            self.executor_.spin()
        except (ExternalShutdownException, KeyboardInterrupt):
            pass

    def publish_clock(self, ros_ns=None):
        ros_ns = self.clock.now() if ros_ns is None else ros_ns
        self.clock_pub.publish(Clock(clock=Time(nanoseconds=ros_ns).to_msg()))

    def ok(self):
        return not self.stopping and self.context.ok()

    def messages(self):
        """The messages to play, (log time, message), of every file of the bag."""
        self.damage = []
        for message in iter_raw(self.args.bag_path, self.publishers_by_topic.keys(),
                                damage=self.damage):
            yield message.log_time_ns, message

    def publish(self, message):
        if self.clock_pub is not None and (self.args.clock_topics_all
                                           or message.topic in self.clock_triggers):
            self.publish_clock(message.log_time_ns)
        self.publishers_by_topic[message.topic].publish(message.data)

    def sleep(self, seconds):
        deadline = time.monotonic() + seconds
        while self.ok() and time.monotonic() < deadline:
            time.sleep(min(0.1, max(0.0, deadline - time.monotonic())))

    def run(self):
        for publisher in self.publishers_by_topic.values():
            if not wait_for_readers(self, publisher, self.args.wait_for_readers):
                return 0
        if self.args.read_ahead_queue_size != 1000:
            self.get_logger().info("--read-ahead-queue-size: no effect here (messages are "
                                   "read from the file as they are played)")
        if not self.args.start_paused:
            self.clock.resume()
        else:
            self.get_logger().info(f"paused: call {self.get_fully_qualified_name()}/resume "
                                   "(std_srvs/srv/Trigger) or press SPACE to start")
        total = play(self.messages, self.bag_start_ns, self.publish, self.args.options,
                     self.clock, self.ok, self.sleep)
        timeout_ms = self.args.wait_for_all_acked
        timeout = (Duration(seconds=ACK_TIMEOUT_S) if timeout_ms < 0 else
                   Duration(seconds=-1) if timeout_ms == 0 else
                   Duration(nanoseconds=timeout_ms * 1_000_000))
        for publisher in self.publishers_by_topic.values():
            publisher.wait_for_all_acked(timeout)
        self.get_logger().info(f"played {total} messages from {self.args.bag_path}")
        return report_damage("play", self.damage)

    def close(self):
        self.stopping = True
        self.clock.wake()
        if self.keys is not None:
            self.keys.close()
        self.executor_.shutdown(timeout_sec=1.0)
        self.thread.join(timeout=1.0)


@user_boundary("play")
def main(argv=None):
    ours, ros = split_ros_args(sys.argv if argv is None else argv)
    args = parse_args(ours)
    rclpy.init(args=ros)
    try:
        player = Player(args)
    except (BagError, OSError, ImportError, AttributeError, ValueError) as exc:
        print(f"play: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        return player.run()
    except KeyboardInterrupt:
        return 0
    finally:
        player.close()
        player.destroy_node()
        shutdown()


if __name__ == "__main__":
    sys.exit(main())
