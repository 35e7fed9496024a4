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
import struct
import time
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer

METADATA_FILE = "metadata.yaml"
METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
RUN_METADATA_RECORD = "rig"       # our run description (scenario, parameters, revision)
ROSBAG2_METADATA_RECORD = "rosbag2"
# A chunk is closed (and so safe on disk) at least this often, even if small: by log
# time as messages come, and by wall time (flush_if_due) when they stop.
FLUSH_PERIOD_NS = 1_000_000_000
CHUNK_SIZE_BYTES = 1024 * 1024


class BagError(RuntimeError):
    """A bag that cannot be written or read as asked."""


# Exit status of info, play, metrics and plot when they used every intact message of
# a damaged bag (after saying what was lost).
EXIT_DAMAGED = 3


def report_damage(tool, damage):
    """Print what a damaged bag lost (stderr); the exit status to use."""
    import sys
    for problem in damage:
        print(f"{tool}: error: {problem}", file=sys.stderr)
    if damage:
        print(f"{tool}: error: the bag is damaged; the result above uses every intact message. "
              "`rig_bag recover BAG` repairs it.", file=sys.stderr)
        return EXIT_DAMAGED
    return 0


# What a damaged MCAP file raises while it is read front to back.
STREAM_ERRORS = (McapError, struct.error, ValueError, EOFError, OSError, KeyError)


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
        self.unflushed = 0                  # messages not yet on disk
        self.last_flush_wall_ns = time.monotonic_ns()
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
        self.unflushed += 1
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
        self.unflushed = 0
        self.last_flush_wall_ns = time.monotonic_ns()

    def flush_if_due(self):
        """Flush if messages have waited FLUSH_PERIOD_NS of wall time (the recorder calls
        this while it waits, so that a stall does not keep them in memory)."""
        if self.unflushed and time.monotonic_ns() - self.last_flush_wall_ns >= FLUSH_PERIOD_NS:
            self.flush(self.last_flush_ns)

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
    files = mcap_files(path)
    if not files:
        raise BagError(f"{path}: neither {METADATA_FILE} nor .mcap files")
    return files


def mcap_files(directory):
    """The .mcap files in a directory, in split order (name_0, name_1, ..., name_10)."""
    return sorted(Path(directory).glob("*.mcap"), key=lambda p: (len(p.name), p.name))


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


def annotate(path, key, value):
    """Add ``key: value`` (text) to the custom_data of a bag directory's metadata.yaml,
    after it was written (run_rig.sh: the run's check). The MCAP files are left as
    they are."""
    meta_path = Path(path) / METADATA_FILE
    if not meta_path.is_file():
        raise BagError(f"{path}: no {METADATA_FILE} to annotate (the recorder did not close "
                       "the bag)")
    tree = yaml.safe_load(meta_path.read_text())
    info = tree["rosbag2_bagfile_information"]
    info.setdefault("custom_data", {})
    info["custom_data"] = dict(info["custom_data"] or {}, **{key: str(value)})
    scratch = meta_path.with_suffix(".yaml.tmp")
    with open(scratch, "w") as out:
        yaml.safe_dump(tree, out, sort_keys=False)
    os.replace(scratch, meta_path)


def run_description(path):
    """The run's description (scenario, parameters, revision): metadata.yaml's
    custom_data, else the first file's "rig" metadata record; {} if neither."""
    meta = read_metadata(path)
    if meta is not None and meta.get("custom_data"):
        return dict(meta["custom_data"])
    stream = FileStream(bag_files(path)[0])
    for _ in stream.messages():  # the record comes first: stop at the first message
        break
    return dict(stream.metadata.get(RUN_METADATA_RECORD, {}))


@dataclass
class RawMessage:
    topic: str
    type: str
    log_time_ns: int
    publish_time_ns: int
    data: bytes
    qos: str              # offered_qos_profiles (YAML) of the channel
    schema: object = None  # the mcap Schema record (for decoding)


class FileStream:
    """One MCAP file read front to back, record by record, without its index: so that
    a file cut short (a killed recorder) or with a corrupted chunk still gives every
    message of its intact chunks. What is wrong goes into ``problems``, one sentence
    each, naming the file and what was lost."""

    def __init__(self, file_path):
        self.path = Path(file_path)
        self.schemas, self.channels, self.metadata = {}, {}, {}
        self.problems = []
        self.complete = False       # the footer was reached
        self.valid_bytes = 0        # end of the last intact record
        self.chunks_skipped = 0

    def messages(self):
        """(schema, channel, message) of every intact message, in file order."""
        with open(self.path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            records = StreamReader(f, emit_chunks=True, validate_crcs=True).records
            while True:
                try:
                    record = next(records)
                except StopIteration:
                    break
                except STREAM_ERRORS as exc:
                    if self.valid_bytes == size:
                        self.problems.append(
                            f"{self.path.name}: ends after byte {size} without its footer (the "
                            "recorder did not close it): what it had not yet flushed is lost")
                    else:
                        self.problems.append(
                            f"{self.path.name}: damaged or cut short after byte {self.valid_bytes} "
                            f"of {size} ({type(exc).__name__}: {exc}): the "
                            f"{size - self.valid_bytes} bytes after it are lost")
                    return
                self.valid_bytes = f.tell()
                if isinstance(record, Chunk):
                    try:
                        inner = breakup_chunk(record, validate_crc=True)
                    except Exception as exc:  # noqa: BLE001 - zstd, lz4, CRC, record parsing:
                        # whatever the damage, this chunk is lost and the next one may be fine
                        self.chunks_skipped += 1
                        self.problems.append(
                            f"{self.path.name}: a corrupted chunk skipped (log times "
                            f"{record.message_start_time / 1e9:.3f}-"
                            f"{record.message_end_time / 1e9:.3f} s; {type(exc).__name__}: {exc})")
                        continue
                else:
                    inner = [record]
                for r in inner:
                    if isinstance(r, Message):
                        channel = self.channels.get(r.channel_id)
                        if channel is not None:
                            yield self.schemas.get(channel.schema_id), channel, r
                    elif isinstance(r, Schema):
                        self.schemas[r.id] = r
                    elif isinstance(r, Channel):
                        self.channels[r.id] = r
                    elif isinstance(r, Metadata):
                        self.metadata[r.name] = dict(r.metadata)
                    elif isinstance(r, Footer):
                        self.complete = True
        if not self.complete:
            self.problems.append(f"{self.path.name}: cut short, no footer after byte "
                                 f"{self.valid_bytes} (the recorder did not close it)")


def check_damage(damage, problems):
    """Add problems to the caller's ``damage`` list, or raise if it gave none."""
    if not problems:
        return
    if damage is None:
        raise BagError("; ".join(problems) + ". `rig_bag recover BAG` repairs the bag.")
    damage.extend(problems)


def iter_raw(path, topics=None, damage=None):
    """Every message of a bag (all files) in log-time order.

    A damaged file gives every message of its intact chunks; what was lost goes into
    the list ``damage`` (without one, BagError is raised at the end)."""
    wanted = set(topics) if topics else None
    problems = []

    def one_file(file_path):
        stream = FileStream(file_path)
        for schema, channel, message in stream.messages():
            if wanted is None or channel.topic in wanted:
                yield (message.log_time, str(file_path), message.sequence,
                       RawMessage(channel.topic, schema.name if schema else "", message.log_time,
                                  message.publish_time, message.data,
                                  channel.metadata.get("offered_qos_profiles", ""), schema))
        problems.extend(stream.problems)
    for *_, message in heapq.merge(*(one_file(p) for p in bag_files(path)),
                                   key=lambda item: item[:3]):
        yield message
    check_damage(damage, problems)


def _summary(file_path):
    """The file's summary section, or None if the file has none (or a broken one)."""
    try:
        with open(file_path, "rb") as f:
            return make_reader(f).get_summary()
    except STREAM_ERRORS:
        return None


def _scanned_counts(file_path, problems):
    """{topic: (type, qos, count)} and (first, last) log time, by reading every message."""
    stream = FileStream(file_path)
    counts, start, end = {}, None, None
    for schema, channel, message in stream.messages():
        kind, qos, n = counts.get(channel.topic, (
            schema.name if schema else "", channel.metadata.get("offered_qos_profiles", ""), 0))
        counts[channel.topic] = (kind, qos, n + 1)
        start = message.log_time if start is None else min(start, message.log_time)
        end = message.log_time if end is None else max(end, message.log_time)
    problems.extend(stream.problems)
    return counts, start, end


def _file_table(file_path, problems):
    """Per-topic counts and log-time span of one file: from its summary where it is
    intact, else by reading it through."""
    summary = _summary(file_path)
    if summary is None or summary.statistics is None:
        return _scanned_counts(file_path, problems)
    table = {}
    for channel_id, channel in summary.channels.items():
        schema = summary.schemas.get(channel.schema_id)
        count = summary.statistics.channel_message_counts.get(channel_id, 0)
        kind, qos, total = table.get(channel.topic, (
            schema.name if schema else "", channel.metadata.get("offered_qos_profiles", ""), 0))
        table[channel.topic] = (kind, qos, total + count)
    stats = summary.statistics
    span = (stats.message_start_time, stats.message_end_time) if stats.message_count else (None, None)
    return (table, *span)


def _add_counts(total, table):
    """Add one file's {topic: (type, qos, count)} into ``total``."""
    for topic, (kind, qos, count) in table.items():
        total[topic] = (kind, qos, total.get(topic, (kind, qos, 0))[2] + count)


def topic_table(path, damage=None):
    """{topic: (type, offered_qos_profiles YAML, count)} of every file."""
    table, problems = {}, []
    for file_path in bag_files(path):
        _add_counts(table, _file_table(file_path, problems)[0])
    check_damage(damage, problems)
    return table


def info(path, damage=None):
    """What `rig_bag info` prints: duration, start, size, count and type per topic."""
    files = bag_files(path)
    start = end = None
    topics, problems = {}, []
    for file_path in files:
        table, s, e = _file_table(file_path, problems)
        _add_counts(topics, table)
        if s is not None:
            start = s if start is None else min(start, s)
            end = e if end is None else max(end, e)
    check_damage(damage, problems)
    return {"path": str(path), "files": [str(p) for p in files],
            "size_bytes": sum(p.stat().st_size for p in files),
            "start_ns": start, "duration_s": ((end - start) / 1e9) if start is not None else 0.0,
            "message_count": sum(count for _, _, count in topics.values()),
            "topics": {name: {"type": kind, "count": count}
                       for name, (kind, _, count) in sorted(topics.items())},
            "run": run_description(path), "damage": problems}


# ---------------------------------------------------------------- the rig's runs

RIG_TOPICS = ("/rig/encoders", "/rig/bit_load", "/rig/torque_command", "/rig/motor_torque",
              "/rig/controller_state", "/rig/bit_estimate")
# /rig/controller_state names -> Trajectory columns
CONTROLLER_STATE_COLUMNS = {"surface": "surface_rad_s", "equivalent_torque": "equivalent_torque_nm",
                            "switching_torque": "switching_torque_nm", "enabled": "controller_on"}


def _stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def rig_samples(path, damage=None):
    """The rig's samples in a bag, by stamp: {column: array}, with the names of
    rig_core.simulate.COLUMNS (those the topics carry; the rest NaN).

    time_s counts from the first encoder sample (0 in lockstep, where stamps are
    sim time from 0); a sample without its command, torque or state has NaN there.
    A damaged bag gives every intact sample, its damage into ``damage`` (see iter_raw).
    """
    import numpy as np
    from mcap_ros2.decoder import DecoderFactory
    from .simulate import COLUMNS
    rows, decoders, factory = {}, {}, DecoderFactory()
    for raw in iter_raw(path, topics=RIG_TOPICS, damage=damage):
        if raw.type not in decoders:
            decoders[raw.type] = factory.decoder_for("cdr", raw.schema)
        msg = decoders[raw.type](raw.data)
        row = rows.setdefault(_stamp_ns(msg), {})
        if raw.topic == "/rig/encoders":
            row["theta_t_rad"], row["theta_b_rad"] = msg.position
            row["omega_t_rad_s"], row["omega_b_rad_s"] = msg.velocity
        elif raw.topic == "/rig/bit_load":
            row["bit_torque_nm"] = msg.wrench.torque.z
        elif raw.topic == "/rig/torque_command":
            row["command_torque_nm"] = msg.wrench.torque.z
        elif raw.topic == "/rig/motor_torque":
            row["motor_torque_nm"] = msg.wrench.torque.z
        elif raw.topic == "/rig/bit_estimate":  # the observer's: [twist, bit]
            row["twist_estimate_rad"], row["omega_b_estimate_rad_s"] = (msg.position[0],
                                                                        msg.velocity[1])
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


# ---------------------------------------------------------------- repair

DAMAGED_SUFFIX = ".damaged"  # the original of a repaired file is kept beside it


def recover(path):
    """Repair a bag whose recorder died (kill -9, power loss) or whose files were
    damaged: every message of every intact chunk is kept, each damaged file is
    rewritten (its original kept as NAME.mcap.damaged), and metadata.yaml is rebuilt
    from what the files hold. Returns a report: per file what was recovered and lost.
    """
    import shutil
    directory = Path(path)
    if not directory.is_dir():
        raise BagError(f"{directory}: not a bag directory")
    files = mcap_files(directory)
    if not files:
        raise BagError(f"{directory}: no .mcap files to recover")
    topics, rows, custom, report = {}, [], {}, {"bag": str(directory), "files": []}
    for file_path in files:
        stream = FileStream(file_path)
        messages = list(stream.messages())
        times = [m.log_time for _, _, m in messages]
        custom = custom or stream.metadata.get(RUN_METADATA_RECORD, {})
        entry = {"file": file_path.name, "intact": not stream.problems,
                 "messages": len(messages), "lost": list(stream.problems),
                 "last_log_time_ns": max(times, default=None), "per_topic": {}}
        file_topics = {}
        for schema, channel, _ in messages:
            if channel.topic not in file_topics:
                file_topics[channel.topic] = TopicInfo(
                    name=channel.topic, type=schema.name if schema else "",
                    offered_qos_profiles=yaml.safe_load(
                        channel.metadata.get("offered_qos_profiles") or "[]") or [],
                    type_description_hash=channel.metadata.get("topic_type_hash", ""),
                    definition=schema.data.decode() if schema else "")
        if stream.problems:  # rewrite what is left as a complete file
            scratch = directory / f".recovering_{file_path.stem}"
            shutil.rmtree(scratch, ignore_errors=True)
            writer = BagWriter(scratch, custom_data=stream.metadata.get(RUN_METADATA_RECORD, {}))
            for topic in file_topics.values():
                writer.add_topic(TopicInfo(**{**topic.__dict__, "message_count": 0}))
            for _, channel, message in messages:
                writer.write(channel.topic, message.data, message.log_time, message.publish_time)
            writer.close()
            file_path.rename(file_path.with_name(file_path.name + DAMAGED_SUFFIX))
            (scratch / f"{scratch.name}_0.mcap").rename(file_path)
            shutil.rmtree(scratch)
        for _, channel, _ in messages:
            entry["per_topic"][channel.topic] = entry["per_topic"].get(channel.topic, 0) + 1
        for name, topic in file_topics.items():
            known = topics.setdefault(name, TopicInfo(**{**topic.__dict__, "message_count": 0}))
            known.message_count += entry["per_topic"][name]
        start = min(times) if times else 0
        rows.append((file_path.name, start, (max(times) - start) if times else 0, len(messages)))
        report["files"].append(entry)
    with open(directory / METADATA_FILE, "w") as out:
        yaml.safe_dump({"rosbag2_bagfile_information": bag_metadata(topics.values(), rows, custom)},
                       out, sort_keys=False)
    report["messages"] = sum(e["messages"] for e in report["files"])
    report["intact"] = all(e["intact"] for e in report["files"])
    return report
