"""/diagnostics (diagnostic_msgs/DiagnosticArray), the ROS convention for a node's
health: one DiagnosticStatus per node, its values as strings."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

LEVELS = {"ok": DiagnosticStatus.OK, "warn": DiagnosticStatus.WARN,
          "error": DiagnosticStatus.ERROR, "stale": DiagnosticStatus.STALE}


def status_array(node, level, message, values, hardware_id=""):
    """A DiagnosticArray stamped now (the node's clock) with one status named after the
    node; ``values`` a mapping, written with str()."""
    status = DiagnosticStatus(level=LEVELS[level], name=node.get_fully_qualified_name(),
                              message=message, hardware_id=hardware_id,
                              values=[KeyValue(key=str(k), value=str(v)) for k, v in values.items()])
    array = DiagnosticArray(status=[status])
    array.header.stamp = node.get_clock().now().to_msg()
    return array
