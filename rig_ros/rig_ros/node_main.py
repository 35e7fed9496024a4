"""The parts every rig node shares: main(), and waiting for its readers."""

import gc
import sys
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from rig_core.params import ParameterError

# Wall-clock seconds before a node says what it is waiting for.
PATIENCE_S = 5.0
DISCOVERY_POLL_S = 0.01
EXIT_BAD_PARAMETER = 2
RCLError = _rclpy.RCLError


def main(node_class, name):
    """Initialise rclpy, build the node (a bad parameter exits 2 naming it), run it."""
    rclpy.init(args=sys.argv)
    try:
        node = node_class()
    except ParameterError as exc:
        print(f"{name}: error: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return EXIT_BAD_PARAMETER
    # Keep the garbage collector's full passes (milliseconds with numpy, numba and
    # rclpy loaded) out of the loop: what exists now is never collected.
    gc.freeze()
    code = 0
    try:
        code = node.run() or 0
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if node.context.ok():
            raise
        # shut down (SIGINT/SIGTERM) while publishing or waiting: a clean stop
    finally:
        node.inbox.close()
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def _wait_for(node, count, current, what):
    started = time.monotonic()
    said = False
    while current() < count:
        if not node.context.ok():
            return False
        if not said and time.monotonic() - started > PATIENCE_S:
            node.get_logger().info(f"waiting for {count} {what} ({current()} so far)")
            said = True
        time.sleep(DISCOVERY_POLL_S)
    return True


def wait_for_readers(node, publisher, count):
    """Block until ``count`` readers are matched to ``publisher``: a reliable, volatile
    writer delivers nothing to a reader that matches after the message was sent.

    Discovery runs in the middleware's threads, so this only polls; it takes no
    message (those stay queued) and returns False if the node is shut down."""
    return _wait_for(node, count, publisher.get_subscription_count,
                     f"reader(s) of {publisher.topic_name}")


def wait_for_writers(node, subscription, count):
    """Block until ``count`` writers are matched to ``subscription``."""
    return _wait_for(node, count, subscription.get_publisher_count,
                     f"writer(s) of {subscription.topic_name}")
