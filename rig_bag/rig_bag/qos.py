"""QoS profiles as rosbag2 (metadata version 9) writes them, and back."""

import yaml
from rclpy.duration import Duration
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, InvalidQoSProfileException,
                       LivelinessPolicy, QoSProfile, ReliabilityPolicy)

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


# ros2bag.api's keys of a QoS override file
_POLICY_KEYS = {"history": HistoryPolicy, "reliability": ReliabilityPolicy,
                "durability": DurabilityPolicy, "liveliness": LivelinessPolicy}
_DURATION_KEYS = ("deadline", "lifespan", "liveliness_lease_duration")


def _override_duration(value):
    if not value:
        return Duration()
    try:
        duration = Duration(seconds=value["sec"], nanoseconds=value["nsec"])
    except (KeyError, TypeError):
        raise ValueError("Time overrides must include both seconds (sec) and nanoseconds "
                         "(nsec).") from None
    if duration < Duration(seconds=0):
        raise ValueError("Time duration may not be a negative value.")
    return duration


def _override_profile(profile):
    """ros2bag.api.interpret_dict_as_qos_profile."""
    if not isinstance(profile, dict):
        raise ValueError(f"a QoS profile is a mapping of policies, not {profile!r}")
    values = {}
    for key, value in profile.items():
        if key in _DURATION_KEYS:
            values[key] = _override_duration(value)
        elif key in _POLICY_KEYS:
            try:
                values[key] = _POLICY_KEYS[key].get_from_short_key(str(value))
            except KeyError:
                choices = ", ".join(p.name.lower() for p in _POLICY_KEYS[key])
                raise ValueError(f"`{key}: {value}`: one of {choices}") from None
        elif key == "depth":
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"`depth: {value}`: a whole number >= 0 expected")
            values[key] = value
        elif key == "avoid_ros_namespace_conventions":
            if not isinstance(value, bool):
                raise ValueError(f"`{key}: {value}`: true or false expected")
            values[key] = value
        else:
            raise ValueError(f"Unexpected key `{key}` for QoS profile.")
    try:
        return QoSProfile(**values)
    except InvalidQoSProfileException as exc:
        raise ValueError(" ".join(str(a) for a in exc.args)) from None


def load_overrides(path):
    """{topic: QoSProfile} of a --qos-profile-overrides-path file (ros2bag.api's
    convert_yaml_to_qos_profile); ValueError or OSError naming the file and topic."""
    with open(path) as f:
        try:
            tree = yaml.safe_load(f)
        except yaml.YAMLError as exc:
            raise ValueError(f"{path}: not valid YAML ({exc})") from None
    if not isinstance(tree, dict):
        raise ValueError(f"{path}: a mapping of topic names to QoS profiles expected")
    overrides = {}
    for topic, profile in tree.items():
        try:
            overrides[str(topic)] = _override_profile(profile)
        except ValueError as exc:
            raise ValueError(f"{path}: {topic}: {exc}") from None
    return overrides


__all__ = ["load_overrides", "to_dict", "from_dict", "subscription_for", "type_hash_string",
           "Duration", "LivelinessPolicy"]
