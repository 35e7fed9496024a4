"""rosbag2-compatible MCAP bags, without ROS: writing (for rig_bag's recorder) and
reading (for the recorder's player, ``rigctl metrics`` and ``rigctl plot``).

Layout, as rosbag2 with its MCAP storage plugin writes it (metadata version 9):

    DIR/metadata.yaml     rosbag2_bagfile_information
    DIR/DIR_0.mcap        profile "ros2"; then DIR_1.mcap, ... when split

Each MCAP file has one schema per message type (encoding ros2msg, the complete
definition), one channel per topic (message encoding cdr; metadata
offered_qos_profiles as a YAML string and topic_type_hash), messages with log_time =
receive time and publish_time = the header stamp where there is one, chunk indexes
and statistics, a metadata record "rosbag2" (serialized_metadata) written at close,
and a metadata record "rig" (this project's run description) written first, so that
a bare or truncated file still says what it holds.
"""

import heapq
import os
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
RUN_METADATA_RECORD = "rig"       # our run description (scenario, parameters, revision)
ROSBAG2_METADATA_RECORD = "rosbag2"
# A chunk is closed (and so safe on disk) at least this often, even if small.
FLUSH_PERIOD_NS = 1_000_000_000
CHUNK_SIZE_BYTES = 1024 * 1024


class BagError(RuntimeError):
    """A bag that cannot be written or read as asked."""


@dataclass
class TopicInfo:
    name: str
    type: str                       # e.g. sensor_msgs/msg/JointState
    offered_qos_profiles: list      # rosbag2 v9 dicts (see rig_bag.qos)
    type_description_hash: str      # RIHS01_...
    definition: str                 # complete ros2msg definition
    message_count: int = 0


@dataclass
class _File:
    path: Path
    stream: object
    writer: Writer
    channels: dict = field(default_factory=dict)  # topic -> channel id
    schemas: dict = field(default_factory=dict)   # type -> schema id
    start_ns: int = None
    end_ns: int = None
    message_count: int = 0


class BagWriter:
    """Writes a rosbag2 directory; split into files by log-time span or size."""

    def __init__(self, directory, compression="zstd", split_duration_ns=None,
                 split_size_bytes=None, custom_data=None, library="rig_bag"):
        self.directory = Path(directory)
        if self.directory.exists() and any(self.directory.iterdir()):
            raise BagError(f"{self.directory}: already exists and is not empty")
        self.directory.mkdir(parents=True, exist_ok=True)
        self.compression = {"zstd": CompressionType.ZSTD, "none": CompressionType.NONE}[compression]
        self.split_duration_ns = split_duration_ns
        self.split_size_bytes = split_size_bytes
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.library = library
        self.topics = {}
        self.closed_files = []
        self.current = None
        self.sequence = {}
        self.last_flush_ns = None
        self._open_file()

    # -- files
    def _open_file(self):
        index = len(self.closed_files)
        path = self.directory / f"{self.directory.name}_{index}.mcap"
        stream = open(path, "wb")
        writer = Writer(stream, chunk_size=CHUNK_SIZE_BYTES, compression=self.compression)
        writer.start(profile="ros2", library=self.library)
        writer.add_metadata(RUN_METADATA_RECORD, self.custom_data)
        self.current = _File(path=path, stream=stream, writer=writer)
        for topic in self.topics.values():
            self._register(topic)

    def _close_file(self):
        f = self.current
        f.writer.add_metadata(ROSBAG2_METADATA_RECORD, {
            "serialized_metadata": yaml.safe_dump(self._metadata(include_current=True),
                                                  sort_keys=False)})
        f.writer.finish()
        f.stream.close()
        self.closed_files.append(f)
        self.current = None

    def _register(self, topic):
        f = self.current
        if topic.type not in f.schemas:
            f.schemas[topic.type] = f.writer.register_schema(
                name=topic.type, encoding="ros2msg", data=topic.definition.encode())
        f.channels[topic.name] = f.writer.register_channel(
            topic=topic.name, message_encoding="cdr", schema_id=f.schemas[topic.type],
            metadata={"offered_qos_profiles": yaml.safe_dump(topic.offered_qos_profiles,
                                                             sort_keys=False).rstrip("\n")
                      if topic.offered_qos_profiles else "",
                      "topic_type_hash": topic.type_description_hash})

    # -- writing
    def add_topic(self, topic):
        if topic.name in self.topics:
            raise BagError(f"topic {topic.name} added twice")
        self.topics[topic.name] = topic
        self.sequence[topic.name] = 0
        self._register(topic)

    def write(self, topic, data, log_time_ns, publish_time_ns):
        f = self.current
        if f.start_ns is not None and self._split_due(f, log_time_ns):
            self._close_file()
            self._open_file()
            f = self.current
        self.sequence[topic] += 1
        f.writer.add_message(channel_id=f.channels[topic], log_time=log_time_ns, data=data,
                             publish_time=publish_time_ns, sequence=self.sequence[topic])
        f.start_ns = log_time_ns if f.start_ns is None else min(f.start_ns, log_time_ns)
        f.end_ns = log_time_ns if f.end_ns is None else max(f.end_ns, log_time_ns)
        f.message_count += 1
        self.topics[topic].message_count += 1
        # bound what a crash can take: close a chunk at least every FLUSH_PERIOD_NS
        if self.last_flush_ns is None:
            self.last_flush_ns = log_time_ns
        elif log_time_ns - self.last_flush_ns >= FLUSH_PERIOD_NS:
            self.flush(log_time_ns)

    def flush(self, now_ns=None):
        """Close the chunk in progress and push it to the file."""
        self.current.writer.flush()
        self.last_flush_ns = now_ns

    def _split_due(self, f, log_time_ns):
        if self.split_duration_ns and log_time_ns - f.start_ns >= self.split_duration_ns:
            return True
        return bool(self.split_size_bytes) and f.path.stat().st_size >= self.split_size_bytes

    def close(self):
        """Finish the open file and write metadata.yaml."""
        if self.current is not None:
            self._close_file()
            with open(self.directory / METADATA_FILE, "w") as out:
                yaml.safe_dump({"rosbag2_bagfile_information": self._metadata()}, out,
                               sort_keys=False)

    # -- metadata
    def _metadata(self, include_current=False):
        files = list(self.closed_files) + ([self.current] if include_current and self.current
                                           else [])
        return bag_metadata(self.topics.values(), [
            (f.path.name, f.start_ns or 0, (f.end_ns or 0) - (f.start_ns or 0), f.message_count)
            for f in files], self.custom_data)


def bag_metadata(topics, files, custom_data):
    """rosbag2_bagfile_information (version 9) for [TopicInfo] and
    [(relative path, start ns, duration ns, message count)]."""
    starts = [start for _, start, _, count in files if count]
    ends = [start + duration for _, start, duration, count in files if count]
    start = min(starts) if starts else 0
    return {
        "version": METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": (max(ends) - start) if ends else 0},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(count for *_, count in files),
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": "cdr",
                                "offered_qos_profiles": t.offered_qos_profiles,
                                "type_description_hash": t.type_description_hash},
             "message_count": t.message_count} for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [path for path, *_ in files],
        "files": [{"path": path, "starting_time": {"nanoseconds_since_epoch": s},
                   "duration": {"nanoseconds": d}, "message_count": n}
                  for path, s, d, n in files],
        "custom_data": dict(custom_data),
        "ros_distro": os.environ.get("ROS_DISTRO", ROS_DISTRO),
    }


# ---------------------------------------------------------------- reading

def bag_files(path):
    """The MCAP files of a bag directory (in order) or a bare .mcap."""
    path = Path(path)
    if path.is_file():
        return [path]
    if not path.is_dir():
        raise BagError(f"{path}: no such bag (a rosbag2 directory or a .mcap file)")
    meta = read_metadata(path)
    if meta is not None:
        return [path / p for p in meta["relative_file_paths"]]
    files = sorted(path.glob("*.mcap"), key=lambda p: (len(p.name), p.name))
    if not files:
        raise BagError(f"{path}: neither {METADATA_FILE} nor .mcap files")
    return files


def read_metadata(path):
    """rosbag2_bagfile_information of a bag directory; None for a bare file or a
    directory without metadata.yaml."""
    meta_path = Path(path) / METADATA_FILE
    if not meta_path.is_file():
        return None
    try:
        return yaml.safe_load(meta_path.read_text())["rosbag2_bagfile_information"]
    except (yaml.YAMLError, KeyError, TypeError) as exc:
        raise BagError(f"{meta_path}: not a rosbag2 metadata file ({exc})") from None


def run_description(path):
    """The run's description (scenario, parameters, revision): metadata.yaml's
    custom_data, else the first file's "rig" metadata record; {} if neither."""
    meta = read_metadata(path)
    if meta is not None and meta.get("custom_data"):
        return dict(meta["custom_data"])
    with open(bag_files(path)[0], "rb") as f:
        for record in make_reader(f).iter_metadata():
            if record.name == RUN_METADATA_RECORD:
                return dict(record.metadata)
    return {}


@dataclass
class RawMessage:
    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    qos: str  # offered_qos_profiles (YAML) of the channel


def iter_raw(path, topics=None):
    """Every message of a bag (all files) in log-time order."""
    def one_file(file_path):
        with open(file_path, "rb") as f:
            reader = make_reader(f)
            for schema, channel, message in reader.iter_messages(
                    topics=list(topics) if topics else None, log_time_order=True):
                yield (message.log_time, str(file_path), message.sequence,
                       RawMessage(channel.topic, schema.name if schema else "", message.log_time,
                                  message.publish_time, message.data,
                                  channel.metadata.get("offered_qos_profiles", "")))
    for *_, message in heapq.merge(*(one_file(p) for p in bag_files(path)),
                                   key=lambda item: item[:3]):
        yield message


def topic_table(path):
    """{topic: (type, offered_qos_profiles YAML, count)} from the files' summaries."""
    table = {}
    for file_path in bag_files(path):
        with open(file_path, "rb") as f:
            summary = make_reader(f).get_summary()
        if summary is None:
            continue
        for channel_id, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            count = summary.statistics.channel_message_counts.get(channel_id, 0) \
                if summary.statistics else 0
            kind, qos, total = table.get(channel.topic, (
                schema.name if schema else "", channel.metadata.get("offered_qos_profiles", ""), 0))
            table[channel.topic] = (kind, qos, total + count)
    return table


def info(path):
    """What `rig_bag info` prints: duration, start, size, count and type per topic."""
    files = bag_files(path)
    start = end = None
    for file_path in files:
        with open(file_path, "rb") as f:
            summary = make_reader(f).get_summary()
        if summary is not None and summary.statistics and summary.statistics.message_count:
            s, e = summary.statistics.message_start_time, summary.statistics.message_end_time
            start = s if start is None else min(start, s)
            end = e if end is None else max(end, e)
    topics = topic_table(path)
    return {"path": str(path), "files": [str(p) for p in files],
            "size_bytes": sum(p.stat().st_size for p in files),
            "start_ns": start, "duration_s": ((end - start) / 1e9) if start is not None else 0.0,
            "message_count": sum(count for _, _, count in topics.values()),
            "topics": {name: {"type": kind, "count": count}
                       for name, (kind, _, count) in sorted(topics.items())},
            "run": run_description(path)}


# ---------------------------------------------------------------- the rig's runs

RIG_TOPICS = ("/rig/encoders", "/rig/bit_load", "/rig/torque_command", "/rig/motor_torque",
              "/rig/controller_state")
# /rig/controller_state names -> Trajectory columns
CONTROLLER_STATE_COLUMNS = {"surface": "surface_rad_s", "equivalent_torque": "equivalent_torque_nm",
                            "switching_torque": "switching_torque_nm", "enabled": "controller_on"}


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def rig_samples(path):
    """The rig's samples in a bag, by stamp: {column: array}, with the names of
    rig_core.simulate.COLUMNS (those the topics carry; the rest NaN).

    time_s counts from the first encoder sample (0 in lockstep, where stamps are
    sim time from 0); a sample without its command, torque or state has NaN there.
    """
    import numpy as np
    from mcap_ros2.decoder import DecoderFactory
    from .simulate import COLUMNS
    rows = {}
    for file_path in bag_files(path):
        with open(file_path, "rb") as f:
            reader = make_reader(f, decoder_factories=[DecoderFactory()])
            for _, channel, _, msg in reader.iter_decoded_messages(topics=list(RIG_TOPICS)):
                row = rows.setdefault(_stamp_ns(msg), {})
                if channel.topic == "/rig/encoders":
                    row["theta_t_rad"], row["theta_b_rad"] = msg.position
                    row["omega_t_rad_s"], row["omega_b_rad_s"] = msg.velocity
                elif channel.topic == "/rig/bit_load":
                    row["bit_torque_nm"] = msg.wrench.torque.z
                elif channel.topic == "/rig/torque_command":
                    row["command_torque_nm"] = msg.wrench.torque.z
                elif channel.topic == "/rig/motor_torque":
                    row["motor_torque_nm"] = msg.wrench.torque.z
                else:
                    for name, value in zip(msg.name, msg.position):
                        if name in CONTROLLER_STATE_COLUMNS:
                            row[CONTROLLER_STATE_COLUMNS[name]] = value
    stamps = sorted(s for s, row in rows.items() if "omega_b_rad_s" in row)
    if not stamps:
        raise BagError(f"{path}: no /rig/encoders samples")
    out = {name: np.array([rows[s].get(name, np.nan) for s in stamps])
           for name in COLUMNS if name != "time_s"}
    out["time_s"] = (np.array(stamps, dtype=np.int64) - stamps[0]) / 1e9
    out["stamp_ns"] = np.array(stamps, dtype=np.int64)
    return out
