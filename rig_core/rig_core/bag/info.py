"""What a bag holds, topic by topic: every message decoded and counted, compared with
the file's summary."""

from rig_core.bag.layout import ContentProblem, bag_files
from rig_core.bag.reader import Decoders, FileStream, check_damage, run_description


def _file_table(file_path, problems, decode=False):
    """Per-topic {topic: (type, qos, count)} and (first, last) log time of the messages
    of one file that can be read (with ``decode``: and decoded with their schema; those
    that do not decode are problems of content), every chunk read."""
    stream = FileStream(file_path)
    decoders, undecodable = Decoders(), {}
    table, start, end = {}, None, None
    for schema, channel, message in stream.messages():
        if decode:
            try:
                decoders.decode(schema, channel.message_encoding, message.data)
            except Exception as exc:  # noqa: BLE001 - whatever bad CDR makes the decoder raise
                failures = undecodable.setdefault((channel.topic, schema.name if schema else ""),
                                                  [0, exc])
                failures[0] += 1
                continue
        kind, qos, n = table.get(channel.topic, (
            schema.name if schema else "", channel.metadata.get("offered_qos_profiles", ""), 0))
        table[channel.topic] = (kind, qos, n + 1)
        start = message.log_time if start is None else min(start, message.log_time)
        end = message.log_time if end is None else max(end, message.log_time)
    for channel in stream.channels.values():  # the topics all of whose messages are lost
        if channel.topic not in table:
            schema = stream.schemas.get(channel.schema_id)
            table[channel.topic] = (schema.name if schema else "",
                                    channel.metadata.get("offered_qos_profiles", ""), 0)
    problems.extend(stream.problems)
    for (topic, kind), (count, exc) in undecodable.items():
        problems.append(ContentProblem(
            f"{stream.path.name}: {topic}: {count} message{'s' if count > 1 else ''} that "
            f"do{'' if count > 1 else 'es'} not decode as {kind or 'its type'} "
            f"({type(exc).__name__}: {exc}), not counted"))
    return table, start, end


def _add_counts(total, table):
    """Add one file's {topic: (type, qos, count)} into ``total``."""
    for topic, (kind, qos, count) in table.items():
        total[topic] = (kind, qos, total.get(topic, (kind, qos, 0))[2] + count)


def topic_table(path, damage=None):
    """{topic: (type, offered_qos_profiles YAML, count)} of every file (the messages
    that can be read)."""
    table, problems = {}, []
    for file_path in bag_files(path, problems):
        _add_counts(table, _file_table(file_path, problems)[0])
    check_damage(damage, problems)
    return table


def info(path, damage=None):
    """What `rig_bag info` prints: duration, start, size, count and type per topic.

    Every chunk is read and every message decoded with its schema: the counts are of
    the messages that can be used, and whatever is wrong (damage, or messages that do
    not decode) is in "damage" (and ``damage``; see check_damage)."""
    problems = []
    files = bag_files(path, problems)
    start = end = None
    topics = {}
    for file_path in files:
        table, s, e = _file_table(file_path, problems, decode=True)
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
            "run": run_description(path), "damage": [str(p) for p in problems]}
