"""ROS parameters of the rig's nodes.

Every node declares all of the core's parameters under their YAML names
(``plant.J_t``, ``controller.on_intervals_s``, ...; defaults from rig_core's
config/rig.yaml) and its own settings (defaults from its package's
config/<package>.yaml). Both are loaded with ``--ros-args --params-file``; the core
validates them and a bad or unknown one stops the node at start with the key named.

ROS parameters cannot hold null or nested lists: see rig_core.params.to_ros_value
for the form the core's values take (absent torque limits -.inf / .inf, on/off
intervals as a flat list).
"""

from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

from rig_core import params as rig_params
from rig_core.params import fields

from .contract import TIME_MODES


def _settings_defaults(package):
    path = Path(get_package_share_directory(package)) / "config" / f"{package}.yaml"
    tree = yaml.safe_load(path.read_text()) or {}
    for group in tree.values():
        if isinstance(group, dict) and "ros__parameters" in group:
            return rig_params.flatten(group["ros__parameters"])
    return {}


def _declare(node, key, default, description, dynamic):
    descriptor = ParameterDescriptor(description=description, dynamic_typing=dynamic)
    try:
        return node.declare_parameter(key, default, descriptor).value
    except (InvalidParameterTypeException, InvalidParameterValueException) as exc:
        raise rig_params.ParameterError(f"{key}: {exc}") from None


def declare(node, package):
    """Declare and validate; returns (RigParams, {setting: value}).

    No node is put on sim time: in lockstep they all compute from the messages' stamps
    and none needs ROS time (only /diagnostics is stamped with it: wall time), so no
    node of the loop reads /clock (reading it cost each of them a message and a time
    update per sample). ``use_sim_time`` may still be set like any ROS parameter.

    Raises rig_core.params.ParameterError naming the key on any bad or unknown value.
    """
    units = {key: (unit, doc) for key, unit, _, doc in rig_params.describe()}
    flat = {}
    for key, value in rig_params.default_flat().items():
        unit, doc = units[key]
        raw = _declare(node, key, rig_params.to_ros_value(key, value), f"{doc} [{unit}]",
                       dynamic=True)
        flat[key] = rig_params.from_ros_value(key, raw)
    settings = {key: _declare(node, key, value, f"{package} setting", dynamic=False)
                for key, value in _settings_defaults(package).items()}
    # Overrides nobody declared are typos: refuse them rather than run with defaults.
    declared = set(flat) | set(settings) | {"use_sim_time"}
    unknown = sorted(k for k in node._parameter_overrides if k not in declared
                     and not k.startswith("qos_overrides."))
    if unknown:
        raise rig_params.ParameterError(f"{unknown[0]}: unknown parameter of {node.get_name()}")
    for key, value in settings.items():  # (ROS has checked each one's type)
        if not isinstance(value, bool):
            fields.convert(key, value, setting_of(key, value, package))
    return rig_params.from_flat(flat), settings


def setting_of(key, value, package):
    """The node setting ``key`` as the validation engine knows it (rig_core.params.fields),
    from its value's kind: counts and periods are numbers, none negative; time_mode
    one of TIME_MODES; other words free."""
    doc = f"{package} setting"
    if key == "time_mode":
        check, kind = fields.one_of(*TIME_MODES), fields.TEXT
    elif isinstance(value, str):
        check, kind = None, fields.TEXT
    else:
        check, kind = fields.non_negative, fields.NUMBER
    return fields.setting(fields.NO_UNIT, doc, check, kind).metadata
