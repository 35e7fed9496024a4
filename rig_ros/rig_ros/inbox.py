"""A node's receive loop without the executor's per-message cost.

Measured here: the executor costs about 250 us per message (3,500-4,000 msg/s),
taking a message directly about 20 us, and a wait on a wait set about 90 us. So
the inbox owns every subscription of its node (the data topics and the /clock
subscription of sim time): it drains them with ``take_message`` on the node's own
thread and blocks on one reused wait set only when nothing is queued. Services and
parameter requests are served by an executor in a background thread, which never
sees the subscriptions or the publishers' event handlers (their callback group
refuses the executor).
"""

import threading
import time

from rclpy._rclpy_pybind11 import RCLError
from rclpy.callback_groups import CallbackGroup
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

# Longest single block on the wait set, so that shutdown is noticed promptly.
WAIT_SLICE_S = 0.05


class _InboxGroup(CallbackGroup):
    """Entities the executor must leave alone: the inbox takes their messages."""

    def can_execute(self, entity):
        return False

    def beginning_execution(self, entity):
        return False

    def ending_execution(self, entity):
        pass


class _Publisher:
    """A publisher whose publish() waits while the middleware cannot take the message.

    A reliable keep-all writer keeps every message until each matched reader has
    acknowledged it; a reader whose node died without saying goodbye stays matched
    until its participant lease runs out, and the writer's history can fill before
    that ("cannot publish data"). Then publish() retries every RETRY_PERIOD_S, saying
    so once, until the dead reader is dropped (or the node is stopped)."""

    RETRY_PERIOD_S = 0.01

    def __init__(self, publisher, inbox):
        self._publisher, self._inbox = publisher, inbox

    def publish(self, msg):
        try:
            self._publisher.publish(msg)
            return
        except RCLError as exc:
            problem = exc
        logger = self._inbox._node.get_logger()
        logger.warning(f"{self._publisher.topic_name}: cannot publish now ({problem}); a reader "
                       "that stopped answering holds the history until its lease runs out: "
                       "retrying")
        started = time.monotonic()
        while self._inbox.ok():
            time.sleep(self.RETRY_PERIOD_S)
            try:
                self._publisher.publish(msg)
            except RCLError:
                continue
            logger.info(f"{self._publisher.topic_name}: publishing again after "
                        f"{time.monotonic() - started:.1f} s")
            return

    def __getattr__(self, name):  # everything else is the publisher's
        return getattr(self._publisher, name)


class Inbox:
    def __init__(self, node):
        self._node = node
        self._group = _InboxGroup()
        self._subscriptions = []
        self._wait_set = None
        self._stopping = False
        self.adopt()  # before the executor starts, so that it never takes from them
        self._executor = SingleThreadedExecutor(context=node.context)
        self._executor.add_node(node)
        self._thread = threading.Thread(target=self._serve, name="services", daemon=True)
        self._thread.start()

    def _serve(self):
        try:
            self._executor.spin()
        except (ExternalShutdownException, KeyboardInterrupt):
            pass

    def publisher(self, msg_type, topic, qos):
        """Create a publisher whose QoS-event handlers the executor leaves alone
        (waiting on them woke the service thread at every publish), and whose publish()
        waits out a full history (see _Publisher)."""
        return _Publisher(self._node.create_publisher(msg_type, topic, qos,
                                                      callback_group=self._group), self)

    def subscribe(self, msg_type, topic, handler, qos, raw=False):
        """Create a subscription whose messages go to handler(msg), in order
        (serialized bytes with raw=True)."""
        subscription = self._node.create_subscription(msg_type, topic, handler, qos,
                                                      callback_group=self._group, raw=raw)
        self.adopt()
        return subscription

    def adopt(self):
        """Take over subscriptions the node created elsewhere (/clock for sim time),
        and keep every QoS-event handler from the executor: those of the best-effort
        /clock reader fire at each overwritten message and kept it awake."""
        known = {id(s) for s, _ in self._subscriptions}
        for subscription in self._node.subscriptions:
            if id(subscription) not in known:
                subscription.callback_group = self._group
                self._subscriptions.append((subscription, subscription.callback))
                self._wait_set = None
        for waitable in self._node.waitables:
            waitable.callback_group = self._group

    def tap(self, topic, hook):
        """Call hook(msg) before the handler of every message on ``topic`` (e.g. to
        know that sim time has started)."""
        for i, (subscription, handler) in enumerate(self._subscriptions):
            if subscription.topic_name == topic:
                def tapped(msg, handler=handler):
                    hook(msg)
                    handler(msg)
                self._subscriptions[i] = (subscription, tapped)

    def ok(self):
        """False once the node should stop: a stop was requested, or rclpy shut down."""
        return not self._stopping and self._node.context.ok()

    def request_stop(self, *_):
        """Make ok() false (as a signal handler: SIGINT/SIGTERM)."""
        self._stopping = True

    def drain(self):
        """Hand every queued message to its handler, in order; returns how many."""
        count = 0
        for subscription, handler in self._subscriptions:
            take = subscription.handle.take_message
            msg_type, raw = subscription.msg_type, subscription.raw
            while True:
                taken = take(msg_type, raw)
                if taken is None:
                    break
                handler(taken[0])
                count += 1
        return count

    def wait(self, timeout_s):
        """Block until a subscription has data, or for timeout_s at most."""
        if not self._subscriptions:  # (rcl refuses to wait on an empty wait set)
            time.sleep(max(0.0, min(timeout_s, WAIT_SLICE_S)))
            return
        if self._wait_set is None:
            self._wait_set = _rclpy.WaitSet(len(self._subscriptions), 0, 0, 0, 0, 0,
                                            self._node.context.handle)
        self._wait_set.clear_entities()
        for subscription, _ in self._subscriptions:
            self._wait_set.add_subscription(subscription.handle)
        self._wait_set.wait(max(0, int(min(timeout_s, WAIT_SLICE_S) * 1e9)))

    def spin_once(self, timeout_s=WAIT_SLICE_S):
        """Drain; if nothing came, wait up to timeout_s for something to come."""
        if not self.drain() and timeout_s > 0 and self.ok():
            self.wait(timeout_s)

    def spin_until(self, done, deadline=None, patience_s=None, on_impatience=None):
        """Receive until done() is true; False if the context shut down first.

        ``deadline`` (time.monotonic()) bounds each wait so that a caller sleeping
        until then wakes on time; ``on_impatience`` is called once if done() is still
        false after ``patience_s`` of wall time.
        """
        started = time.monotonic()
        while True:
            self.drain()
            if done():
                return True
            if not self.ok():
                return False
            if on_impatience is not None and time.monotonic() - started > patience_s:
                on_impatience()
                on_impatience = None
            timeout = WAIT_SLICE_S if deadline is None else deadline - time.monotonic()
            if timeout > 0:
                self.wait(timeout)

    def close(self):
        """Stop the service thread (before the node is destroyed)."""
        self._executor.shutdown(timeout_sec=1.0)
        self._thread.join(timeout=1.0)
