"""Complete message definitions, as rosbag2 stores them (encoding ros2msg).

The .msg file of the type verbatim, then for each type it depends on, depth first
and each once: a line of 80 '=', a line ``MSG: pkg/Type``, and its .msg file. The
dependencies of a definition are the non-primitive field types it names (a bare type
name belongs to the same package), visited in sorted order, as rosbag2 does.
"""

import re
from functools import lru_cache
from pathlib import Path

from ament_index_python.packages import get_package_share_directory

DELIMITER = "=" * 80 + "\n"
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string"}
# The type at the start of a field line: "pkg/Type" in "pkg/Type[] name".
FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")


def _split(type_name):
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], "msg", parts[1]
    if len(parts) == 3:
        return tuple(parts)
    raise ValueError(f"not a message type name: {type_name!r}")


@lru_cache(maxsize=None)
def _msg_file(type_name):
    package, namespace, name = _split(type_name)
    return (Path(get_package_share_directory(package)) / namespace / f"{name}.msg").read_text()


def _dependencies(text, package):
    deps = set()
    for field_type in FIELD_TYPE.findall(text):
        if field_type in PRIMITIVES:
            continue
        deps.add(field_type if "/" in field_type else f"{package}/{field_type}")
    return sorted(deps)


@lru_cache(maxsize=None)
def complete_definition(type_name):
    """The complete ros2msg definition of e.g. "sensor_msgs/msg/JointState"."""
    seen = set()

    def append(name):
        text = _msg_file(name)
        for dep in _dependencies(text, _split(name)[0]):
            if dep not in seen:
                seen.add(dep)
                text += "\n" + DELIMITER + f"MSG: {dep}\n" + append(dep)
        return text
    return append(type_name)
