"""rig_live_view: every topic of a run, live, over the Foxglove WebSocket protocol.

Each topic is read raw (CDR, as it went over the wire) and served as it came, with its
type's complete ros2msg definition as the schema (rig_bag.msgdefs, the bag's): what
foxglove_bridge does for a ROS 2 graph, with the foxglove-sdk server. Nothing is
decoded or re-encoded.

A viewer can never hold the control loop back: its readers are best-effort (a reliable
writer does not wait for them; what the viewer misses while behind is lost to it
alone), the loop's writers neither wait for it nor resend to it (rig_ros.node_main),
and each Foxglove client has a bounded queue of its own in the SDK whose oldest
message goes when it is full (a client that lags or leaves costs nobody else a
message). It publishes nothing on the rig's topics, /diagnostics included (a bag of
the run records those).

The clients' clock is the rig's: each message is logged at its stamp (header.stamp,
/clock's value; /diagnostics at the rig's time). The rig's time is the latest /clock
in lockstep, else the latest sample's stamp (not the newest stamp of any topic: a
motor torque is stamped up to the converter's delay ahead), so that the next run,
from 0 again, is followed too. In lockstep (time_mode) it is also broadcast as the
server's time, as foxglove_bridge does on sim time, so that a client plots against
simulated seconds; in realtime the stamps are wall-clock time, the clients' own.
"""

import dataclasses
import time

import foxglove
from foxglove.websocket import Capability
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from rig_bag.msgdefs import complete_definition
from rig_bag.record import message_class
from rig_core import topics
from rig_core.params import ParameterError, fields
from rig_ros import contract, parameters
from rig_ros.inbox import Inbox
from rig_ros.node_main import main as node_main

PACKAGE = "rig_live_view"
LARGEST_PORT = 65535


def _port(value):
    return None if 0 <= value <= LARGEST_PORT else f"must be 0 .. {LARGEST_PORT}"


def _topic_list(value):
    unknown = [t for t in _topics(value) if t not in topics.LIVE_TOPICS]
    return (f"{', '.join(t.lstrip('/') for t in unknown)}: not a topic of the rig (known: "
            f"{', '.join(t.lstrip('/') for t in topics.LIVE_TOPICS)})" if unknown else None)


def _topics(value):
    """The topics setting ("rig/encoders,clock") as names from the root; "" -> every
    topic of a run."""
    items = [item.strip() for item in value.split(",") if item.strip()]
    return tuple("/" + item.lstrip("/") for item in items) or topics.LIVE_TOPICS


@dataclasses.dataclass(frozen=True)
class LiveViewSettings:
    port: int = fields.setting(fields.NO_UNIT, "TCP port of the WebSocket server", _port,
                               fields.WHOLE)
    address: str = fields.setting(fields.NO_UNIT, "address to listen on", kind=fields.TEXT)
    topics: str = fields.setting(fields.NO_UNIT, "topics to serve", _topic_list, fields.TEXT)
    reader_depth: int = fields.setting("messages", "depth of each reader",
                                       fields.whole_positive, fields.WHOLE)
    client_backlog_messages: int = fields.setting("messages", "queue of each client",
                                                  fields.whole_positive, fields.WHOLE)
    time_period_s: float = fields.setting("s", "time broadcast period", fields.positive)

    @classmethod
    def of(cls, settings):
        """From the node's settings; a bad one raises ParameterError naming it."""
        return cls(**{f.name: fields.convert(f.name, settings[f.name], f.metadata)
                      for f in dataclasses.fields(cls)})


class LiveView(Node):
    def __init__(self):
        super().__init__(topics.LIVE_VIEW_NODE)
        _, self.settings = parameters.declare(self, PACKAGE)
        self.config = config = LiveViewSettings.of(self.settings)
        self.sim_time = self.settings["time_mode"] == "lockstep"
        self.foxglove = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name=self.get_fully_qualified_name(), host=config.address, port=config.port,
                capabilities=[Capability.Time] if self.sim_time else [], context=self.foxglove,
                message_backlog_size=config.client_backlog_messages)
        except RuntimeError as exc:  # (the SDK's FoxgloveError)
            raise ParameterError(f"address = {config.address!r}, port = {config.port}: cannot "
                                 f"listen there ({exc}): is the port another program's "
                                 "(-p port:=N; run_rig.sh --live PORT), or the address not "
                                 "this host's?") from None
        self.rig_time_ns = self.told_ns = 0
        self.inbox = Inbox(self, count_stamps=False)  # (a viewer may run for days)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=config.reader_depth,
                         reliability=ReliabilityPolicy.BEST_EFFORT,
                         durability=DurabilityPolicy.VOLATILE)
        self.channels = {}
        for topic in _topics(config.topics):
            type_name = topics.TYPES[topic]
            # a relative name: it follows the node's namespace, as the run's nodes do
            subscription = self.inbox.subscribe(
                message_class(type_name), topic.lstrip("/"),
                lambda data, t=topic: self.forward(t, data), qos, raw=True)
            schema = foxglove.Schema(name=type_name, encoding="ros2msg",
                                     data=complete_definition(type_name).encode())
            self.channels[topic] = foxglove.Channel(subscription.topic_name, schema=schema,
                                                    message_encoding="cdr",
                                                    context=self.foxglove)
        self.served = dict.fromkeys(self.channels, 0)
        # (no /clock in realtime; neither served: an unstamped message is logged at now)
        time_topic = topics.CLOCK if self.sim_time and topics.CLOCK in self.channels \
            else topics.ENCODERS
        self.time_topic = time_topic if time_topic in self.channels else None

    def forward(self, topic, data):
        stamp = contract.raw_stamp(data) if topic in contract.STAMPED_TOPICS else None
        if topic == self.time_topic and stamp is not None:
            self.rig_time_ns = stamp
        if stamp is None and self.time_topic is not None:
            stamp = self.rig_time_ns
        self.channels[topic].log(data, log_time=stamp)
        self.served[topic] += 1

    def run(self):
        self.get_logger().info(
            f"live view at ws://{self.config.address}:{self.server.port} ({len(self.channels)} "
            "topics; Foxglove: Open connection -> Foxglove WebSocket)")
        period_s = self.config.time_period_s
        next_tell_s = 0.0
        try:
            while self.inbox.ok():
                self.inbox.spin_once(period_s)
                now_s = time.monotonic()
                if self.sim_time and now_s >= next_tell_s and self.rig_time_ns != self.told_ns:
                    self.server.broadcast_time(self.rig_time_ns)
                    self.told_ns, next_tell_s = self.rig_time_ns, now_s + period_s
        finally:
            self.server.stop()
            self.get_logger().info("served: " + ", ".join(
                f"{self.channels[t].topic()} {n}" for t, n in self.served.items()))
        return 0


def main():
    return node_main(LiveView, PACKAGE)


if __name__ == "__main__":
    raise SystemExit(main())
