#!/usr/bin/env python3
"""Recording throughput: the highest rate `ros2 run rig_bag record` takes with zero loss.

A publisher in this process sends small stamped messages (geometry_msgs/PointStamped,
reliable keep-all, as the rig's topics) at rising rates for a few seconds each, into a
new bag per rate; a rate passes when the bag holds every message published and the
publisher kept at least 95 % of the rate. Prints the highest passing rate and the
bytes on disk per message there.

    python bench/record.py [--json]        (after `source scripts/env.sh`)
Target on the 2-core machine: max_zero_loss_msg_per_s >= 20000.
"""

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
import yaml
from geometry_msgs.msg import PointStamped
from rclpy.duration import Duration
from rclpy.serialization import serialize_message

from rig_ros.contract import rig_qos

RATES = (5000, 10000, 20000, 30000, 40000, 50000, 60000, 80000)
SECONDS = 3.0
KEPT_RATE = 0.95
TOPIC = "/bench/points"
TICK_S = 0.001


def messages(count):
    """count distinct serialized messages (made before timing: the publisher's cost
    should not be what is measured)."""
    message = PointStamped()
    out = []
    for i in range(count):
        message.header.stamp.sec, message.header.stamp.nanosec = divmod(i, 1_000_000_000)
        message.point.x = float(i)
        out.append(serialize_message(message))
    return out


def publish_at(publisher, rate, seconds):
    """Publish rate*seconds messages, paced per millisecond; returns (count, wall s)."""
    payloads = messages(int(rate * seconds))
    total = len(payloads)
    per_tick = rate * TICK_S
    start = time.monotonic()
    sent = 0
    while sent < total:
        due = int(min(total, (time.monotonic() - start) / TICK_S * per_tick + per_tick))
        while sent < due:
            publisher.publish(payloads[sent])
            sent += 1
        time.sleep(max(0.0, start + (sent / per_tick) * TICK_S - time.monotonic()))
    return sent, time.monotonic() - start


def one_rate(node, publisher, rate, folder, env):
    bag = folder / f"rate_{rate}"
    recorder = subprocess.Popen(["ros2", "run", "rig_bag", "record", "-o", str(bag), "--topics",
                                 TOPIC], env=env, stdout=subprocess.DEVNULL,
                                stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    while publisher.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.02)
    sent, wall_s = publish_at(publisher, rate, SECONDS)
    publisher.wait_for_all_acked(Duration(seconds=60))
    recorder.send_signal(signal.SIGINT)
    recorder.wait(timeout=120)
    while publisher.get_subscription_count() > 0:  # the next bag's recorder must rediscover
        time.sleep(0.02)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    recorded = meta["message_count"]
    size = sum(p.stat().st_size for p in bag.glob("*.mcap"))
    return {"rate": rate, "published": sent, "recorded": recorded, "achieved": sent / wall_s,
            "bytes_per_msg": size / max(recorded, 1)}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    log = (lambda *a: print(*a, file=sys.stderr)) if args.json else print
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "ROS_DOMAIN_ID": str(1 + os.getpid() % 100)}
    os.environ.update(env)
    rclpy.init()
    node = rclpy.create_node("bench_record_source")
    publisher = node.create_publisher(PointStamped, TOPIC, rig_qos())
    folder = Path(tempfile.mkdtemp(prefix="bench_record_"))
    best = None
    try:
        for rate in RATES:
            r = one_rate(node, publisher, rate, folder, env)
            passed = r["recorded"] == r["published"] and r["achieved"] >= KEPT_RATE * rate
            log(f"{rate:>6} msg/s: published {r['published']} (at {r['achieved']:.0f} msg/s), "
                f"recorded {r['recorded']}, {r['bytes_per_msg']:.1f} bytes/msg on disk: "
                f"{'zero loss' if passed else 'FAIL'}")
            if not passed:
                break
            best = r
    finally:
        node.destroy_node()
        rclpy.shutdown()
        shutil.rmtree(folder, ignore_errors=True)
    result = {"max_zero_loss_msg_per_s": best["rate"] if best else 0,
              "bytes_per_msg": best["bytes_per_msg"] if best else None,
              "seconds_per_rate": SECONDS}
    log(f"highest zero-loss rate: {result['max_zero_loss_msg_per_s']} msg/s")
    if args.json:
        print(json.dumps(result))


if __name__ == "__main__":
    main()
