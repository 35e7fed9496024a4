"""A stand-in for the `ros2` command where ros2cli is not installed (PyPI ROS 2 has
no ros2cli). `make setup` installs it as .venv/bin/ros2 only then.

Only the `run` verb: `ros2 run [--prefix CMD] PACKAGE EXECUTABLE [ARGS...]`, with
ros2run's lookup: the package's prefix from the ament index, then the one
executable file named EXECUTABLE under <prefix>/lib/<package>/ (dot-folders
skipped). The executable replaces this process (exec), so signals and the exit
code are its own. Every other verb says it needs a ROS 2 installation.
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


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: ros2 run [--prefix PREFIX] package_name executable_name [argv ...]\n\n"
              "This is the project's fallback for ros2cli, which is not installed here: it\n"
              "provides the `run` verb only. Other verbs need a ROS 2 installation.")
        return 0
    if argv[0] != "run":
        print(f"ros2 {argv[0]}: not available here; this `ros2` is the project's fallback and "
              "provides only `ros2 run`. The other verbs need a ROS 2 installation (ros2cli).",
              file=sys.stderr)
        return EXIT_ERROR
    return run(argv[1:])


if __name__ == "__main__":
    sys.exit(main())
