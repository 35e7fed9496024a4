"""ros2 run rig_bag play: replay a bag (a rosbag2 directory or a bare .mcap).

Messages are published as recorded (raw CDR), with each topic's recorded QoS, in
log-time order and paced by log time (x --rate). --clock publishes the bag's time
on /clock. --wait-for-readers holds the start until every played topic has that
many readers, so that nothing is published into the void; at the end the player
waits until every reader has acknowledged every message.
"""

import argparse
import sys
import time

import rclpy
import yaml
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.time import Time
from rosgraph_msgs.msg import Clock

from rig_core.bag import BagError, iter_raw, report_damage, topic_table
from rig_core.boundary import user_boundary
from rig_core.topics import CLOCK as CLOCK_TOPIC
from rig_ros.node_main import shutdown, wait_for_readers

from . import qos as bag_qos
from .record import message_class, split_ros_args

ACK_TIMEOUT_S = 30.0


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="ros2 run rig_bag play", description=__doc__)
    parser.add_argument("bag", help="rosbag2 directory or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    parser.add_argument("--loop", action="store_true", help="play again and again")
    parser.add_argument("--clock", nargs="?", type=float, const=40.0, metavar="HZ",
                        help="publish /clock at HZ (default 40) with the bag's time")
    parser.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                        help="start S seconds into the bag")
    parser.add_argument("--topics", nargs="+", metavar="T", help="play only these topics")
    parser.add_argument("--remap", nargs="+", default=[], metavar="OLD:=NEW",
                        help="publish topic OLD as NEW")
    parser.add_argument("--wait-for-readers", type=int, default=0, metavar="N",
                        help="start once every played topic has N readers")
    args = parser.parse_args(argv)
    if not args.rate > 0:
        parser.error("--rate must be > 0")
    args.remaps = {}
    for item in args.remap:
        old, sep, new = item.partition(":=")
        if not sep:
            parser.error(f"--remap {item!r}: expected OLD:=NEW")
        args.remaps[old] = new
    return args


class Player(Node):
    def __init__(self, args):
        super().__init__("rig_bag_player")
        self.args = args
        self.publishers_by_topic = {}
        self.damage = []  # what a damaged bag lost (said once, at the end)
        for topic, (type_name, qos_yaml, _) in topic_table(args.bag, damage=[]).items():
            if args.topics and topic not in args.topics:
                continue
            profiles = yaml.safe_load(qos_yaml) if qos_yaml else None
            qos = bag_qos.from_dict(profiles[0] if profiles else {})
            self.publishers_by_topic[topic] = self.create_publisher(
                message_class(type_name), args.remaps.get(topic, topic), qos)
        if not self.publishers_by_topic:
            raise BagError(f"{args.bag}: nothing to play"
                           + (f" on {' '.join(args.topics)}" if args.topics else ""))
        self.clock_pub = (self.create_publisher(Clock, CLOCK_TOPIC, 10)
                          if args.clock else None)

    def play_once(self):
        """Publish every message once; returns how many."""
        first = start_wall = None
        next_clock = 0.0
        count = 0
        offset_ns = int(self.args.start_offset * 1e9)
        damage = []
        for message in iter_raw(self.args.bag, self.publishers_by_topic.keys(), damage=damage):
            if first is None:
                first = message.log_time_ns
            if message.log_time_ns < first + offset_ns:
                continue
            if start_wall is None:
                start_wall = time.monotonic() - (message.log_time_ns - first - offset_ns) / 1e9 \
                    / self.args.rate
            due = start_wall + (message.log_time_ns - first - offset_ns) / 1e9 / self.args.rate
            while True:
                now = time.monotonic()
                if self.clock_pub and now >= next_clock:
                    bag_time = first + offset_ns + int((now - start_wall) * self.args.rate * 1e9)
                    self.clock_pub.publish(Clock(clock=Time(
                        nanoseconds=min(bag_time, message.log_time_ns)).to_msg()))
                    next_clock = now + 1.0 / self.args.clock
                if now >= due or not self.context.ok():
                    break
                wake = min(due, next_clock) if self.clock_pub else due
                time.sleep(max(0.0, wake - now))
            if not self.context.ok():
                break
            self.publishers_by_topic[message.topic].publish(message.data)
            count += 1
        self.damage = damage
        return count

    def run(self):
        for publisher in self.publishers_by_topic.values():
            if not wait_for_readers(self, publisher, self.args.wait_for_readers):
                return 0
        total = 0
        while self.context.ok():
            total += self.play_once()
            if not self.args.loop:
                break
        for publisher in self.publishers_by_topic.values():
            publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
        self.get_logger().info(f"played {total} messages from {self.args.bag}")
        return report_damage("play", self.damage)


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
        player.destroy_node()
        shutdown()


if __name__ == "__main__":
    sys.exit(main())
