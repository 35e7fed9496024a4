"""A stand-in for the `ros2` command where ros2cli is not installed (PyPI ROS 2 has
no ros2cli). `make setup` installs it as .venv/bin/ros2 only then.

`ros2 run [--prefix CMD] PACKAGE EXECUTABLE [ARGS...]`, with ros2run's lookup: the
package's prefix from the ament index, then the one executable file named EXECUTABLE
under <prefix>/lib/<package>/ (dot-folders skipped). The executable replaces this
process (exec), so signals and the exit code are its own.

`ros2 param set|get|describe|list NODE ...`, as ros2param (Jazzy) does them, through
the node's parameter services: the same arguments, output and exit codes (a refused
set prints "Setting parameter failed: REASON" on stderr and exits 0, as ros2param).

Every other verb says it needs a ROS 2 installation.
"""

import argparse
import os
import shlex
import sys

EXIT_ERROR = 1


def executable_paths(package):
    """Every executable file under <prefix>/lib/<package>, as ros2run lists them."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = get_package_prefix(package)
    except (PackageNotFoundError, ValueError, OSError):
        return None
    paths = []
    for dirpath, dirnames, filenames in os.walk(os.path.join(prefix, "lib", package)):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith("."))
        paths += [os.path.join(dirpath, f) for f in sorted(filenames)
                  if os.access(os.path.join(dirpath, f), os.X_OK)]
    return paths


def run(argv):
    parser = argparse.ArgumentParser(prog="ros2 run", description="Run a package specific "
                                     "executable (fallback: see `ros2 --help`).")
    parser.add_argument("--prefix", help="Prefix command, which should go before the executable "
                        "(e.g. --prefix 'gdb -ex run --args').")
    parser.add_argument("package_name", help="Name of the ROS package")
    parser.add_argument("executable_name", help="Name of the executable")
    parser.add_argument("argv", nargs=argparse.REMAINDER,
                        help="Pass arbitrary arguments to the executable")
    args = parser.parse_args(argv)
    paths = executable_paths(args.package_name)
    if paths is None:
        print(f"Package '{args.package_name}' not found", file=sys.stderr)
        return EXIT_ERROR
    matches = [p for p in paths if os.path.basename(p) == args.executable_name]
    if not matches:
        print("No executable found", file=sys.stderr)
        return EXIT_ERROR
    if len(matches) > 1:
        print("Multiple executables found:" + "".join(f"\n- {p}" for p in matches),
              file=sys.stderr)
        return EXIT_ERROR
    command = (shlex.split(args.prefix) if args.prefix else []) + [matches[0]] + args.argv
    sys.stdout.flush()
    os.execvp(command[0], command)


PARAM_VERBS = ("set", "get", "describe", "list")
DISCOVERY_S = 5.0
TYPE_NAMES = {0: "not set", 1: "boolean", 2: "integer", 3: "double", 4: "string",
              5: "byte array", 6: "boolean array", 7: "integer array", 8: "double array",
              9: "string array"}  # (ros2param.api.get_parameter_type_string)


def _absolute(node_name):
    return node_name if node_name.startswith("/") else "/" + node_name


def _param_call(node_name, timeout_s, call):
    """call(client) -> future, on a parameter client of ``node_name``; its result, or
    None when the node is not there (or does not answer)."""
    import rclpy
    from rclpy.parameter_client import AsyncParameterClient
    rclpy.init()
    try:
        node = rclpy.create_node("_ros2cli_param_fallback")
        client = AsyncParameterClient(node, _absolute(node_name))
        # (no ros2 daemon here: each call is a new participant, whose discovery of the
        # node takes about a second, so it waits at least DISCOVERY_S)
        if not client.wait_for_services(timeout_sec=max(float(timeout_s), DISCOVERY_S)):
            return None  # (the verb says "Node not found")
        future = call(client)
        rclpy.spin_until_future_complete(node, future, timeout_sec=max(float(timeout_s), 5.0))
        if not future.done():
            print("Exception while calling service of node "
                  f"'{_absolute(node_name)}': timed out", file=sys.stderr)
            return None
        return future.result()
    finally:
        rclpy.try_shutdown()


def _value_text(value):
    """(label, value) as ros2 param get prints them."""
    labels = {1: ("Boolean value is:", "bool_value"), 2: ("Integer value is:", "integer_value"),
              3: ("Double value is:", "double_value"), 4: ("String value is:", "string_value"),
              5: ("Byte values are:", "byte_array_value"),
              6: ("Boolean values are:", "bool_array_value"),
              7: ("Integer values are:", "integer_array_value"),
              8: ("Double values are:", "double_array_value"),
              9: ("String values are:", "string_array_value")}
    if value.type not in labels:
        return "Parameter not set.", None
    label, field = labels[value.type]
    got = getattr(value, field)
    return label, (got.tolist() if hasattr(got, "tolist") else list(got)
                   if value.type >= 5 else got)


def param(argv):
    parser = argparse.ArgumentParser(prog="ros2 param", description="Various param related "
                                     "sub-commands (fallback: see `ros2 --help`).")
    verbs = parser.add_subparsers(dest="verb", required=True)
    for verb in PARAM_VERBS:
        p = verbs.add_parser(verb)
        p.add_argument("node_name", help="Name of the ROS node")
        p.add_argument("--timeout", metavar="N", type=int, default=1,
                       help="Wait for N seconds until node becomes available (default %(default)s "
                            "sec)")
        if verb == "set":
            p.add_argument("parameter_name")
            p.add_argument("value", help="Value of the parameter")
        elif verb == "get":
            p.add_argument("parameter_name")
            p.add_argument("--hide-type", action="store_true",
                           help="Hide the type information")
        elif verb == "describe":
            p.add_argument("parameter_names", nargs="+")
        else:
            p.add_argument("--param-prefixes", nargs="+", default=[])
    args = parser.parse_args(argv)
    if args.verb == "set":
        from rcl_interfaces.msg import Parameter
        from rclpy.parameter import get_parameter_value
        parameter = Parameter(name=args.parameter_name,
                              value=get_parameter_value(string_value=args.value))
        result = _param_call(args.node_name, args.timeout,
                             lambda c: c.set_parameters([parameter]))
        if result is None:
            return "Node not found"
        outcome = result.results[0]
        if outcome.successful:
            print("Set parameter successful" + (f": {outcome.reason}" if outcome.reason else ""))
        else:
            print("Setting parameter failed" + (f": {outcome.reason}" if outcome.reason else ""),
                  file=sys.stderr)
        return 0
    if args.verb == "get":
        result = _param_call(args.node_name, args.timeout,
                             lambda c: c.get_parameters([args.parameter_name]))
        if result is None:
            return "Node not found"
        if not result.values:
            return "Parameter not set"
        label, value = _value_text(result.values[0])
        print(value if args.hide_type else (f"{label} {value}" if value is not None else label))
        return 0
    if args.verb == "describe":
        result = _param_call(args.node_name, args.timeout,
                             lambda c: c.describe_parameters(args.parameter_names))
        if result is None:
            return "Node not found"
        for d in result.descriptors:
            print("Parameter name:", d.name)
            print("  Type:", TYPE_NAMES.get(d.type, "unknown"))
            if d.description:
                print("  Description:", d.description)
            print("  Constraints:")
            if d.read_only:
                print("    Read only: true")
            ranges = list(d.floating_point_range) + list(d.integer_range)
            if ranges:
                print("    Min value:", ranges[0].from_value)
                print("    Max value:", ranges[0].to_value)
                if ranges[0].step:
                    print("    Step:", ranges[0].step)
            if d.additional_constraints:
                print("    Additional constraints:", d.additional_constraints)
        return 0
    result = _param_call(args.node_name, args.timeout,
                         lambda c: c.list_parameters(args.param_prefixes, 0))
    if result is None:
        return "Node not found"
    print(f"{_absolute(args.node_name)}:")
    for name in sorted(result.result.names):
        print(f"  {name}")
    return 0


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: ros2 run [--prefix PREFIX] package_name executable_name [argv ...]\n"
              "       ros2 param {set,get,describe,list} node_name ...\n\n"
              "This is the project's fallback for ros2cli, which is not installed here: it\n"
              "provides the `run` and `param` verbs. Other verbs need a ROS 2 installation.")
        return 0
    if argv[0] == "param":
        return param(argv[1:])
    if argv[0] != "run":
        print(f"ros2 {argv[0]}: not available here; this `ros2` is the project's fallback and "
              "provides only `ros2 run` and `ros2 param`. The other verbs need a ROS 2 "
              "installation (ros2cli).", file=sys.stderr)
        return EXIT_ERROR
    return run(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
