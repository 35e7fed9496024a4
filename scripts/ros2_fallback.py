"""A stand-in for the `ros2` command where ros2cli is not installed (PyPI ROS 2 has
no ros2cli). `make setup` installs it as .venv/bin/ros2 only then.

Three commands, as ros2cli (Jazzy) has them:

- `ros2 run [--prefix CMD] PACKAGE EXECUTABLE [ARGS...]`, with ros2run's lookup: the
  package's prefix from the ament index, then the one executable file named
  EXECUTABLE under <prefix>/lib/<package>/ (dot-folders skipped). The executable
  replaces this process (exec), so signals and the exit code are its own.
- `ros2 lifecycle nodes|get|set|list`, ros2lifecycle's verbs over the standard
  lifecycle_msgs services (<node>/get_state, <node>/change_state,
  <node>/get_available_transitions, <node>/get_transition_graph), with its output
  and exit codes: "Node not found" and an unknown transition exit 1; a transition
  the node refuses prints "Transitioning failed" on stderr and exits 0, as
  ros2lifecycle does (look at the output, not the exit code). There is no daemon
  (which knows the graph already): each call discovers it for --spin-time, by
  default 2 s where ros2cli's direct node spins 0.5 s, and longer, up to 5 s, while
  a lifecycle service is seen without its node (on this busy host a node came
  seconds after its services); for a named node until it is there, up to 5 s.
- `ros2 param set|get|describe|list NODE ...`, as ros2param does them, through the
  node's parameter services: the same arguments, output and exit codes (a refused
  set prints "Setting parameter failed: REASON" on stderr and exits 0, as
  ros2param). It waits for the node at least 5 s (no daemon, as above).

Every other command says it needs a ROS 2 installation.
"""

import argparse
import os
import shlex
import sys
import time

EXIT_ERROR = 1
# Without a daemon: how long to discover the graph (ros2cli's direct node: 0.5 s), and
# the longest look for a node named on the command line (it ends once it is found).
DEFAULT_SPIN_TIME_S = 2.0
NAMED_NODE_WAIT_S = 5.0
# ros2cli's hidden node's name
NODE_NAME_PREFIX = "_ros2cli"
HIDDEN_NODE_PREFIX = "_"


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


# -- ros2 lifecycle (ros2lifecycle's verbs) -------------------------------------------

class Graph:
    """ros2cli's DirectNode: a hidden node that spins to discover the graph, for
    --spin-time and while it is incomplete (a named node: until ``wanted()`` is true),
    up to NAMED_NODE_WAIT_S."""

    def __init__(self, args, wanted=None):
        spin_time_s = args.spin_time
        if spin_time_s is None:
            spin_time_s = DEFAULT_SPIN_TIME_S if wanted is None else NAMED_NODE_WAIT_S
        import rclpy
        from rclpy.parameter import Parameter
        self.rclpy = rclpy
        rclpy.init(args=[])
        self.node = rclpy.create_node(
            f"{NODE_NAME_PREFIX}_{os.getpid()}", start_parameter_services=False,
            parameter_overrides=[Parameter("use_sim_time", value=args.use_sim_time)],
            automatically_declare_parameters_from_overrides=True)
        started = time.monotonic()
        while not (wanted is not None and wanted(self)):
            waited_s = time.monotonic() - started
            # (the graph is still coming in while a lifecycle service's node is not
            # listed yet: seen here for over 2 s)
            if waited_s >= spin_time_s and (waited_s >= NAMED_NODE_WAIT_S or self.complete()):
                break
            rclpy.spin_once(self.node, timeout_sec=min(0.05, spin_time_s))

    def complete(self):
        """Is the node of every lifecycle service listed?"""
        listed = self.full_names(include_hidden=True)
        return all(service[:-len("/get_state")] in listed
                   for service, types in self.node.get_service_names_and_types()
                   if service.endswith("/get_state") and "lifecycle_msgs/srv/GetState" in types)

    def full_names(self, include_hidden=False):
        return {namespace + ("" if namespace.endswith("/") else "/") + name
                for name, namespace in self.node.get_node_names_and_namespaces()
                if name and (include_hidden or not name.startswith(HIDDEN_NODE_PREFIX))}

    def lifecycle_nodes(self, include_hidden=False):
        """Full names of the nodes that serve <node>/get_state (ros2lifecycle.api)."""
        services = self.node.get_service_names_and_types()
        return {full for full in self.full_names(include_hidden)
                if any(service == f"{full}/get_state" and "lifecycle_msgs/srv/GetState" in types
                       for service, types in services)}

    def call(self, srv_type, service, request):
        """The response, or the exception, of one call (waiting as ros2lifecycle does)."""
        client = self.node.create_client(srv_type, service)
        while not client.service_is_ready():
            self.rclpy.spin_once(self.node, timeout_sec=1.0)
        future = client.call_async(request)
        self.rclpy.spin_until_future_complete(self.node, future)
        return future.result() if future.result() is not None else future.exception()

    def transitions(self, node_name, service="get_available_transitions"):
        from lifecycle_msgs.srv import GetAvailableTransitions
        result = self.call(GetAvailableTransitions, f"{node_name}/{service}",
                           GetAvailableTransitions.Request())
        return result if isinstance(result, Exception) else result.available_transitions

    def close(self):
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def absolute(node_name):
    return node_name if not node_name or node_name.startswith("/") else "/" + node_name


def lifecycle_nodes(args):
    graph = Graph(args)
    try:
        names = graph.lifecycle_nodes(args.all)
    finally:
        graph.close()
    if args.count_nodes:
        print(len(names))
    elif names:
        print(*sorted(names), sep="\n")
    return 0


def lifecycle_get(args):
    from lifecycle_msgs.srv import GetState
    node_name = absolute(args.node_name)
    wanted = (lambda g: node_name in g.lifecycle_nodes(args.include_hidden_nodes)) \
        if node_name else None
    graph = Graph(args, wanted)
    try:
        names = graph.lifecycle_nodes(args.include_hidden_nodes)
        if node_name and node_name not in names:
            return "Node not found"
        states = {name: graph.call(GetState, f"{name}/get_state", GetState.Request())
                  for name in ([node_name] if node_name else names)}
    finally:
        graph.close()
    for name in sorted(states):
        if isinstance(states[name], Exception):
            print(f"Exception while calling service of node '{name}': {states.pop(name)}",
                  file=sys.stderr)
            if args.node_name:
                return EXIT_ERROR
    for name in sorted(states):
        state = states[name].current_state
        print(("" if args.node_name else f"{name}: ") + f"{state.label} [{state.id}]")
    return 0


def lifecycle_set(args):
    from lifecycle_msgs.srv import ChangeState
    node_name = absolute(args.node_name)
    graph = Graph(args, lambda g: node_name in g.lifecycle_nodes(args.include_hidden_nodes))
    try:
        if node_name not in graph.lifecycle_nodes(args.include_hidden_nodes):
            return "Node not found"
        transitions = graph.transitions(node_name)
        if isinstance(transitions, Exception):
            return f"Exception while calling service of node '{args.node_name}': {transitions}"
        chosen = next((t.transition for t in transitions
                       if t.transition.label == args.transition), None)
        if chosen is None:
            chosen = next((t.transition for t in transitions
                           if str(t.transition.id) == args.transition), None)
        if chosen is None:
            return "Unknown transition requested, available ones are:" + "".join(
                f"\n- {t.transition.label} [{t.transition.id}]" for t in transitions)
        result = graph.call(ChangeState, f"{node_name}/change_state",
                            ChangeState.Request(transition=chosen))
    finally:
        graph.close()
    if isinstance(result, Exception):
        print(f"Exception while calling service of node '{args.node_name}': {result}",
              file=sys.stderr)
    elif result.success:
        print("Transitioning successful")
    else:
        print("Transitioning failed", file=sys.stderr)
    return 0


def lifecycle_list(args):
    node_name = absolute(args.node_name)
    graph = Graph(args, lambda g: node_name in g.lifecycle_nodes(args.include_hidden_nodes))
    try:
        if node_name not in graph.lifecycle_nodes(args.include_hidden_nodes):
            return "Node not found"
        transitions = graph.transitions(
            node_name, "get_transition_graph" if args.all else "get_available_transitions")
    finally:
        graph.close()
    if isinstance(transitions, Exception):
        return f"Exception while calling service of node '{args.node_name}': {transitions}"
    for t in transitions:
        print(f"- {t.transition.label} [{t.transition.id}]\n\tStart: {t.start_state.label}"
              f"\n\tGoal: {t.goal_state.label}")
    return 0


def lifecycle(argv):
    parser = argparse.ArgumentParser(prog="ros2 lifecycle",
                                     description="Various lifecycle related sub-commands "
                                     "(the project's fallback of ros2lifecycle)")
    verbs = parser.add_subparsers(title="Commands", dest="verb", metavar="")

    def verb(name, function, help_text):
        sub = verbs.add_parser(name, help=help_text, description=help_text)
        # ros2cli's node strategy options (no daemon here: --no-daemon changes nothing)
        sub.add_argument("--spin-time", type=float, default=None,
                         help="Spin time in seconds to wait for discovery (default "
                              f"{DEFAULT_SPIN_TIME_S}; a named node: until found, up to "
                              f"{NAMED_NODE_WAIT_S})")
        sub.add_argument("-s", "--use-sim-time", action="store_true",
                         help="Enable ROS simulation time")
        sub.add_argument("--no-daemon", action="store_true",
                         help="Do not spawn nor use an already running daemon")
        sub.set_defaults(function=function)
        return sub

    sub = verb("get", lifecycle_get, "Get lifecycle state for one or more nodes")
    sub.add_argument("node_name", nargs="?", help="Name of the ROS node. If no name is "
                     "provided, then get the state for all nodes.")
    sub.add_argument("--include-hidden-nodes", action="store_true",
                     help="Consider hidden nodes as well")
    sub = verb("list", lifecycle_list, "Output a list of available transitions")
    sub.add_argument("node_name", help="Name of the ROS node")
    sub.add_argument("--include-hidden-nodes", action="store_true",
                     help="Consider hidden nodes as well")
    sub.add_argument("-a", "--all", action="store_true", help="Display all existing transitions")
    sub = verb("nodes", lifecycle_nodes, "Output a list of nodes with lifecycle")
    sub.add_argument("-a", "--all", action="store_true", help="Display all nodes even hidden ones")
    sub.add_argument("-c", "--count-nodes", action="store_true",
                     help="Only display the number of nodes discovered")
    sub = verb("set", lifecycle_set, "Trigger lifecycle state transition")
    sub.add_argument("node_name", help="Name of the ROS node")
    sub.add_argument("--include-hidden-nodes", action="store_true",
                     help="Consider hidden nodes as well")
    sub.add_argument("transition", help="The lifecycle transition")
    args = parser.parse_args(argv)
    if args.verb is None:
        parser.print_help()
        return 0
    sys.stdout.reconfigure(line_buffering=True)  # (ros2cli's default)
    try:
        return args.function(args)
    except KeyboardInterrupt:
        return 2  # ros2cli: signal.SIGINT


PARAM_VERBS = ("set", "get", "describe", "list")
DISCOVERY_S = 5.0
TYPE_NAMES = {0: "not set", 1: "boolean", 2: "integer", 3: "double", 4: "string",
              5: "byte array", 6: "boolean array", 7: "integer array", 8: "double array",
              9: "string array"}  # (ros2param.api.get_parameter_type_string)


def _param_call(node_name, timeout_s, call):
    """call(client) -> future, on a parameter client of ``node_name``; its result, or
    None when the node is not there (or does not answer)."""
    import rclpy
    from rclpy.parameter_client import AsyncParameterClient
    rclpy.init()
    try:
        node = rclpy.create_node("_ros2cli_param_fallback")
        client = AsyncParameterClient(node, absolute(node_name))
        # (no ros2 daemon here: each call is a new participant, whose discovery of the
        # node takes about a second, so it waits at least DISCOVERY_S)
        if not client.wait_for_services(timeout_sec=max(float(timeout_s), DISCOVERY_S)):
            return None  # (the verb says "Node not found")
        future = call(client)
        rclpy.spin_until_future_complete(node, future, timeout_sec=max(float(timeout_s), 5.0))
        if not future.done():
            print("Exception while calling service of node "
                  f"'{absolute(node_name)}': timed out", file=sys.stderr)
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
    print(f"{absolute(args.node_name)}:")
    for name in sorted(result.result.names):
        print(f"  {name}")
    return 0


COMMANDS = {"run": run, "lifecycle": lifecycle, "param": param}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: ros2 run [--prefix PREFIX] package_name executable_name [argv ...]\n"
              "       ros2 lifecycle {get,list,nodes,set} ...\n"
              "       ros2 param {set,get,describe,list} node_name ...\n\n"
              "This is the project's fallback for ros2cli, which is not installed here: it\n"
              "provides `ros2 run`, `ros2 lifecycle` and `ros2 param`. Other commands need a\n"
              "ROS 2 installation.")
        return 0
    if argv[0] not in COMMANDS:
        print(f"ros2 {argv[0]}: not available here; this `ros2` is the project's fallback and "
              "provides only `ros2 run`, `ros2 lifecycle` and `ros2 param`. The other commands "
              "need a ROS 2 "
              "installation (ros2cli).", file=sys.stderr)
        return EXIT_ERROR
    return COMMANDS[argv[0]](argv[1:])


if __name__ == "__main__":
    sys.exit(main())
