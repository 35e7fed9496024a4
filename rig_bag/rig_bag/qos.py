"""QoS profiles as rosbag2 (metadata version 9) writes them, and back."""

from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                       ReliabilityPolicy)

# rosbag2 writes an infinite duration as the largest rmw_time_t.
INFINITE = {"sec": 9223372036854775807, "nsec": 4294967295}
NS_INFINITE = 9223372036854775807
# Keep-last depth where the middleware does not say (best-effort topics).
BEST_EFFORT_DEPTH = 1000


def _duration(d):
    ns = d.nanoseconds
    if ns >= NS_INFINITE:
        return dict(INFINITE)
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def to_dict(qos):
    """An rclpy QoSProfile (as a publisher offers it) as a rosbag2 v9 dict."""
    return {"history": qos.history.name.lower(), "depth": qos.depth,
            "reliability": qos.reliability.name.lower(),
            "durability": qos.durability.name.lower(),
            "deadline": _duration(qos.deadline), "lifespan": _duration(qos.lifespan),
            "liveliness": qos.liveliness.name.lower(),
            "liveliness_lease_duration": _duration(qos.liveliness_lease_duration),
            "avoid_ros_namespace_conventions": bool(qos.avoid_ros_namespace_conventions)}


def _policy(enum, value):
    if isinstance(value, int):
        return enum(value)
    return enum[str(value).upper()]


def from_dict(d):
    """The profile to publish a recorded topic with: its reliability and durability;
    keep-all when reliable (the middleware does not report history and depth)."""
    reliability = _policy(ReliabilityPolicy, d.get("reliability", "reliable"))
    durability = _policy(DurabilityPolicy, d.get("durability", "volatile"))
    if reliability == ReliabilityPolicy.RELIABLE:
        return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=reliability,
                          durability=durability)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=BEST_EFFORT_DEPTH,
                      reliability=reliability, durability=durability)


def subscription_for(offered):
    """rosbag2's rule: reliable only if every publisher is, transient-local only if
    every publisher is; keep-all when reliable, so that nothing is dropped."""
    reliable = all(q.reliability == ReliabilityPolicy.RELIABLE for q in offered)
    latched = all(q.durability == DurabilityPolicy.TRANSIENT_LOCAL for q in offered)
    return from_dict({"reliability": "reliable" if reliable else "best_effort",
                      "durability": "transient_local" if latched else "volatile"})


def type_hash_string(type_hash):
    """RIHS01_<hex> from an rclpy TypeHash."""
    return f"RIHS{type_hash.version:02d}_{type_hash.value.hex()}"


__all__ = ["to_dict", "from_dict", "subscription_for", "type_hash_string", "Duration",
           "LivelinessPolicy"]
