#!/usr/bin/env bash
# Run the rig's node graph: every node with `ros2 run`, in the background, with the
# scenario's parameters; wait for the run to end; stop every process it started;
# print the run's metrics, computed from what went over the topics.
usage() {
  cat <<'EOF'
usage: scripts/run_rig.sh [--scenario NAME] [--params FILE] [--set section.key=value ...]
                          [--duration S] [--realtime] [--bag DIR] [--plant sim|daq]
                          [--daq-config FILE] [--dry-run] [--respawn] [--wrap NODE=COMMAND]
                          [--controller PKG/EXE | --controller-cmd 'COMMAND LINE']
                          [--controller-node NAME] [--answer-timeout S] [--namespace NS]
                          [--live [PORT]] [--live-address ADDR]
                          [--json] [--out DIR] [--timeout S]

  --scenario NAME   fig3 (default), fig4a, fig4b, fig8a, fig8b, fig9, table2-a ... table2-f
  --params FILE     YAML parameter file (nested sections or a ROS 2 params file); repeatable
  --set K=V         override one parameter, e.g. --set controller.omega_d=5; repeatable
  --duration S      simulated time (lockstep) or wall time (realtime), s
  --realtime        step on a wall-clock timer (for a real rig / hardware in the loop);
                    default: lockstep, the simulator owns time
  --json            print the metrics as one JSON object (default: a table)
  --out DIR         keep the run's parameters, node logs, samples and metrics here
                    (default: a new folder under $TMPDIR)
  --timeout S       give up (exit 1) after S wall seconds
  --rt-priority N   realtime: run the converter, simulator and controller with
                    SCHED_FIFO priorities N+2, N+1, N (default 50; 0 = normal
                    scheduling), rig_monitor and the recorder N-10 (so too in lockstep
                    with a controller of one's own). Needs root or CAP_SYS_NICE, else
                    normal with a notice
  --bag DIR         record every rig topic, the simulated clock and the controller's
                    internals into a rosbag2 (MCAP) bag DIR, described by its scenario
                    and parameters
  --plant sim|daq   sim (default): rig_sim_node and actuator_node; daq: daq_bridge_node
                    in their place (the real rig through NI-DAQmx, or the core's model as
                    mock hardware, as its DAQ config says); nothing else changes. The
                    bridge is a managed node: `ros2 lifecycle set` configures it (the DAQ
                    opens, the safe torque is written), then activates it (logged in
                    RUN/lifecycle.log)
  --daq-config FILE the DAQ bridge's hardware configuration (default: daq_bridge_node's
                    config/daq.yaml)
  --dry-run         with --plant daq: open the DAQ channels, print one scaled sample,
                    write nothing, and exit (no node is started; what configure opens,
                    never activated)
  --respawn         restart the controller or actuator_node when it dies (as launch's
                    respawn does); lockstep pauses meanwhile and resumes
  --wrap NODE=CMD   start NODE under CMD, e.g. --wrap "smc_controller_node=ip netns exec
                    ctl" (another network namespace) or a remote shell; repeatable (the
                    controller by its node name, --controller-node)
  --controller PKG/EXE
                    run `ros2 run PKG EXE` as the controller, in place of
                    smc_controller_node (a controller of one's own, built in a sourced
                    workspace); its node name is EXE unless --controller-node says
  --controller-cmd 'COMMAND LINE'
                    run any command as the controller (a script under development, e.g.
                    'python3 my_controller.py'); needs --controller-node
  --controller-node NAME
                    the ROS node name that controller creates: the torque commands are
                    taken from that node alone, and the run is checked against it.
                    Either gets the run's `--ros-args --params-file RUN/params.yaml -p
                    time_mode:=MODE` appended. Its contract is the README's topic table:
                    one torque command (wrench.torque.z, N m) per encoder sample,
                    stamped with the sample's header.stamp; default QoS will do
                    (lockstep then bounds the simulator's lead to 8 samples, for a
                    keep-last-10 reader). A sample left unanswered ends the run
                    (after --answer-timeout), exit 1, naming it
  --namespace NS    run the whole rig in the ROS namespace NS (`-r __ns:=/NS` for every
                    node): its topics are under it (NS/rig/..., and the
                    diagnostics and clock), so a second rig runs beside the first on one domain
                    (ROS_DOMAIN_ID=7 for both, one with --namespace rig2); the recorder
                    and the monitor follow. The domain lock is per domain and namespace
  --answer-timeout S
                    lockstep: end the run with an error naming the sample whose answer
                    has not come after S wall seconds (default: 30 with a controller of
                    one's own, else rig_sim_node's answer_timeout_s, 0; 0 = wait for ever)
  --live [PORT]     serve every topic of the run live to Foxglove (rig_live_view: Open
                    connection -> Foxglove WebSocket -> ws://localhost:PORT; default 8765,
                    0 = any free port, printed). A viewer only reads, best-effort, never
                    at a real-time priority (nice 19): the loop neither waits for it nor
                    counts it as a reader, and a client that connects, lags or leaves
                    changes nothing of the run
  --live-address ADDR
                    with --live: listen on ADDR (default 127.0.0.1, this host only;
                    0.0.0.0 = every interface: whoever reaches the host sees the rig)

The plant (rig_sim_node or daq_bridge_node) owns the end of the run: lockstep after
the simulated duration, realtime after the wall time, or Ctrl-C; no other node can
end it. Then every node reports what it sent and received, and the run is checked
(`rigctl run-check`): every sample answered, every command and torque where it had
to go, every message of the run at rig_monitor and the recorder, nothing from a
writer outside the run. A run that fails the check prints its metrics marked
"partial" and names each shortfall.

Discovery is localhost-only unless ROS_AUTOMATIC_DISCOVERY_RANGE is set. The ROS
domain id is one no other run_rig.sh on this host holds (a lock per id, in
$RIG_DOMAIN_LOCK_DIR, default /tmp/rig_ros_domains); an explicit ROS_DOMAIN_ID that
another run holds is refused. Nodes outside the run found on the domain are reported.
Every node stops within seconds when run_rig.sh dies, even by SIGKILL.

Exit status: 0 the run was complete and every node stopped cleanly; 1 a node failed
(or --timeout, or a sample was not answered in lockstep); 2 a bad option or parameter;
3 the run ended but is not complete (short, lossy, input from outside the run, or a
command rejected: a second, different one for a sample, a wrong stamp, a late one);
130 interrupted.
EOF
}

set -uo pipefail
# Signals first: whatever was started gets stopped, whenever this script ends.
interrupted=0
declare -A pid=()
order=()
trap 'interrupted=1' INT TERM
trap 'stop' EXIT
alive() { [ -n "${pid[$1]:-}" ] && kill -0 "${pid[$1]}" 2>/dev/null; }
reap() {  # reap NAME: collect its ended process; any exit but 0 (and 130, our SIGINT,
  # which is how the controller and converter stop) fails the run, named once
  local code
  wait "${pid[$1]}" 2>/dev/null
  code=$?
  pid[$1]=""
  if [ "$code" != 0 ] && [ "$code" != 130 ] && [ "$code" != 127 ]; then
    case " ${failed[*]} " in *" $1 "*) ;; *) failed+=("$1 (exit $code)") ;; esac
  fi
}
# As ros2 launch stops a process: SIGINT, SIGTERM if it is still there SIGTERM_AFTER_S
# later, SIGKILL at SIGKILL_AFTER_S. (A plain rclpy node sometimes sleeps on in
# rcl_wait after its SIGINT: 1 run in ~13 here beside a busy loop; our nodes take
# SIGTERM as SIGINT, and their lockstep flush stays under SIGKILL_AFTER_S.)
SIGTERM_AFTER_S=5 SIGKILL_AFTER_S=15
stop_group() {  # stop the named processes' groups (SIGINT, SIGTERM, SIGKILL)
  local name t any
  for name in "$@"; do alive "$name" && kill -INT -- "-${pid[$name]}" 2>/dev/null; done
  for t in $(seq $((SIGKILL_AFTER_S * 10))); do
    any=0
    for name in "$@"; do alive "$name" && any=1; done
    [ $any = 0 ] && return
    if [ "$t" = $((SIGTERM_AFTER_S * 10)) ]; then
      for name in "$@"; do
        alive "$name" && { echo "run_rig.sh: still running ${SIGTERM_AFTER_S} s after SIGINT;" \
          "sending SIGTERM" >>"$run_dir/$name.log"; kill -TERM -- "-${pid[$name]}" 2>/dev/null; }
      done
    fi
    sleep 0.1
  done
  for name in "$@"; do
    alive "$name" && { echo "run_rig.sh: $name ignored SIGINT and SIGTERM; killing it" >&2; kill -KILL -- "-${pid[$name]}" 2>/dev/null; }
  done
}
stop() {  # writers before their readers: plant, controller, converter, then the observers
  local name
  for name in rig_sim_node daq_bridge_node "${controller_node:-smc_controller_node}" \
              actuator_node rig_monitor recorder live_view; do
    [ -n "${pid[$name]:-}" ] && stop_group "$name"
  done
}

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
die() { echo "run_rig.sh: $*" >&2; exit 2; }
need() { [ $# -ge 2 ] && [ -n "$2" ] || die "$1 needs a value"; }

scenario=fig3 duration="" mode=lockstep bag="" plant=sim json=0 out_dir="" timeout_s="" rt_priority=50
daq_config="" dry_run=0 respawn=0
controller_pkg="" controller_cmd="" controller_node="" answer_timeout="" namespace=/
live=0 live_port="" live_address="" viewer_failure=""
declare -A wrap=()
rigctl_args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) need "$@"; scenario=$2; shift 2 ;;
    --params) need "$@"; rigctl_args+=(--params "$2"); shift 2 ;;
    --set) need "$@"; rigctl_args+=(--set "$2"); shift 2 ;;
    --duration) need "$@"; duration=$2; rigctl_args+=(--duration "$2"); shift 2 ;;
    --realtime) mode=realtime; shift ;;
    --bag) need "$@"; bag=$2; shift 2 ;;
    --plant) need "$@"; plant=$2; shift 2 ;;
    --daq-config) need "$@"; daq_config=$2; shift 2 ;;
    --dry-run) dry_run=1; shift ;;
    --respawn) respawn=1; shift ;;
    --wrap) need "$@"; [[ "$2" == ?*=?* ]] || die "--wrap needs NODE=COMMAND, not '$2'"
            wrap[${2%%=*}]=${2#*=}; shift 2 ;;  # (its node: checked below)
    --controller) need "$@"; [[ "$2" =~ ^[A-Za-z0-9_]+/[A-Za-z0-9_.-]+$ ]] ||
                    die "--controller needs PKG/EXE (a package and its executable), not '$2'"
                  controller_pkg=$2; shift 2 ;;
    --controller-cmd) need "$@"; controller_cmd=$2; shift 2 ;;
    --answer-timeout) need "$@"; [[ "$2" =~ ^[0-9]+([.][0-9]+)?$ ]] ||
                        die "--answer-timeout must be a number of seconds >= 0, not '$2'"
                      answer_timeout=$2; [[ "$2" == *.* ]] || answer_timeout+=".0"  # (a double)
                      shift 2 ;;
    --controller-node) need "$@"; [[ "$2" =~ ^[A-Za-z_][A-Za-z0-9_]*$ ]] ||
                         die "--controller-node must be a ROS node name (letters, digits and _," \
                             "not starting with a digit), not '$2'"
                       controller_node=$2; shift 2 ;;
    --namespace) need "$@"
                 [[ "$2" =~ ^/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*/?$ ]] ||
                   die "--namespace must be a ROS namespace (names of letters, digits and _," \
                       "not starting with a digit, joined by /), not '$2'"
                 namespace=/${2#/}; namespace=${namespace%/}; shift 2 ;;
    --live) live=1; shift  # (PORT is optional: a number right after it)
            if [ $# -gt 0 ] && [[ "$1" =~ ^[0-9]+$ ]]; then live_port=$1; shift; fi ;;
    --live-address) need "$@"; live_address=$2; shift 2 ;;
    --json) json=1; shift ;;
    --out) need "$@"; out_dir=$2; shift 2 ;;
    --timeout) need "$@"; timeout_s=$2; shift 2 ;;
    --rt-priority) need "$@"; rt_priority=$2; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) usage >&2; die "unknown option $1" ;;
  esac
done
# The controller: ours (smc_controller_node) unless --controller or --controller-cmd.
[ -n "$controller_pkg" ] && [ -n "$controller_cmd" ] &&
  die "--controller and --controller-cmd: one controller, not both"
own_controller=1  # 1: smc_controller_node, which takes the run's node settings and reports
if [ -n "$controller_cmd" ]; then
  [ -n "$controller_node" ] || die "--controller-cmd needs --controller-node NAME (the ROS node" \
    "name the command creates: the torque commands are taken from that node alone)"
  own_controller=0
elif [ -n "$controller_pkg" ]; then
  controller_exe=${controller_pkg#*/}
  controller_pkg=${controller_pkg%%/*}
  if [ "$controller_pkg" = smc_controller_node ]; then
    [ "${controller_node:-smc_controller_node}" = smc_controller_node ] ||
      die "--controller-node $controller_node: smc_controller_node's node is smc_controller_node"
  else
    own_controller=0
  fi
  [ -n "$controller_node" ] || controller_node=$controller_exe
  [[ "$controller_node" =~ ^[A-Za-z_][A-Za-z0-9_]*$ ]] || die "--controller" \
    "$controller_pkg/$controller_exe: '$controller_exe' is not a ROS node name; give" \
    "--controller-node NAME"
else
  [ -z "$controller_node" ] || [ "$controller_node" = smc_controller_node ] ||
    die "--controller-node goes with --controller or --controller-cmd"
  controller_pkg=smc_controller_node controller_exe=smc_controller_node
fi
[ -n "$controller_node" ] || controller_node=smc_controller_node
if [ $live = 1 ]; then
  [ -z "$live_port" ] || [ "$live_port" -le 65535 ] ||
    die "--live $live_port: a port is 0 .. 65535"
else
  [ -z "$live_address" ] || die "--live-address goes with --live"
fi
for name in "${!wrap[@]}"; do
  case "$name" in
    rig_sim_node|daq_bridge_node|"$controller_node"|actuator_node|rig_monitor) ;;
    *) die "--wrap $name: not a node of the run (rig_sim_node, daq_bridge_node," \
           "$controller_node, actuator_node, rig_monitor)" ;;
  esac
done
case "$plant" in
  sim) plant_node=rig_sim_node ;;
  daq) plant_node=daq_bridge_node ;;
  *) die "--plant must be sim or daq, not '$plant'" ;;
esac
# The bridge's fully-qualified ROS node name, for `ros2 lifecycle` (in the rig's namespace).
bridge_node=${namespace%/}/daq_bridge_node
if [ "$plant" = sim ] && { [ -n "$daq_config" ] || [ $dry_run = 1 ]; }; then
  die "--daq-config and --dry-run go with --plant daq"
fi
if [ -n "$daq_config" ]; then
  [ -f "$daq_config" ] || die "--daq-config $daq_config: no such file"
  daq_config=$(cd "$(dirname "$daq_config")" && pwd)/$(basename "$daq_config")
fi

# Use the ROS 2 environment already set up (a real ROS 2 with this workspace sourced),
# else the project's own.
if ! command -v ros2 >/dev/null 2>&1 || ! python3 -c \
    'from ament_index_python.packages import get_package_prefix as p; p("rig_sim_node")' \
    >/dev/null 2>&1; then
  [ -f "$root/scripts/env.sh" ] || die "no ROS 2 environment and no scripts/env.sh"
  # shellcheck disable=SC1091
  source "$root/scripts/env.sh" || die "run 'make setup' first"
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# The ROS domain: held with a lock for the whole run (every node inherits the lock's
# file descriptor, so that a domain stays taken while any node of the run lives).
lock_dir="${RIG_DOMAIN_LOCK_DIR:-/tmp/rig_ros_domains}"
mkdir -p "$lock_dir" 2>/dev/null && chmod 1777 "$lock_dir" 2>/dev/null
# One lock per domain and namespace: rigs in two namespaces share no topic.
lock_name() { if [ "$namespace" = / ]; then echo "$1.lock"; else echo "$1${namespace//\//_}.lock"; fi; }
claim_domain() {  # claim_domain ID: true if this run now holds ID (in its namespace)
  { exec {domain_fd}<>"$lock_dir/$(lock_name "$1")"; } 2>/dev/null || return 1
  if flock -n "$domain_fd"; then
    echo "$$" >"$lock_dir/$(lock_name "$1")"
    return 0
  fi
  exec {domain_fd}>&-
  return 1
}
if [ -n "${ROS_DOMAIN_ID:-}" ]; then
  [[ "$ROS_DOMAIN_ID" =~ ^[0-9]+$ ]] && [ "$ROS_DOMAIN_ID" -le 232 ] ||
    die "ROS_DOMAIN_ID must be a whole number 0..232, not '$ROS_DOMAIN_ID'"
  claim_domain "$ROS_DOMAIN_ID" || die "ROS_DOMAIN_ID=$ROS_DOMAIN_ID is held by another run on" \
    "this host in namespace $namespace (run_rig.sh pid $(cat "$lock_dir/$(lock_name \
    "$ROS_DOMAIN_ID")" 2>/dev/null)): two runs in one namespace on one domain cross-talk." \
    "Unset ROS_DOMAIN_ID to get a free one, or give --namespace"
else
  # 1..100 (larger ids reach Linux's ephemeral ports), starting at a place of our own
  found=""
  for i in $(seq 0 99); do
    id=$(( ($$ + i) % 100 + 1 ))
    if claim_domain "$id"; then found=$id; break; fi
  done
  [ -n "$found" ] || die "no free ROS domain id: 100 runs hold one each (locks in $lock_dir)"
  export ROS_DOMAIN_ID=$found
fi
# Every node watches this process and stops when it dies (rig_ros.node_main).
export RIG_RUN_PID=$$
# Fast DDS: send in the publishing thread (about half the hop latency of its default
# asynchronous mode here); ignored by other middlewares.
export RMW_FASTRTPS_PUBLICATION_MODE="${RMW_FASTRTPS_PUBLICATION_MODE:-SYNCHRONOUS}"
# Logs straight to the files (a node killed after a hang keeps what it said).
export RCUTILS_LOGGING_BUFFERED_STREAM="${RCUTILS_LOGGING_BUFFERED_STREAM:-0}"
# Fast DDS: a 5 s participant lease, so that a dead node is noticed (see the file)
rig_ros_share=$(python3 -c 'from ament_index_python.packages import get_package_share_directory as d
print(d("rig_ros"))' 2>/dev/null) || die "rig_ros is not built: run 'make setup'"
export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$rig_ros_share/config/fastdds.xml}"
[[ "$rt_priority" =~ ^[0-9]+$ ]] && [ "$rt_priority" -le 97 ] || die "--rt-priority must be 0..97"
# Realtime: the torque chain preempts everything else (the monitor, other work), the
# converter first since its release is the time-critical event. Measured here: p99
# latency 1.2-1.6 ms with, 3-5 ms without.
# The observers (monitor, recorder) read best-effort and so cannot hold the loop back;
# they run at a real-time priority below the loop's, so that other work on the host
# (a build, a busy loop) does not starve them either.
declare -A priority=()
# The live view (--live) never runs at a real-time priority, and at the lowest of the
# normal ones: it takes the CPU the loop leaves (in lockstep too, where the loop's
# nodes are at normal priority).
live_nice=19
if [ "$mode" = realtime ] && [ "$rt_priority" -gt 0 ]; then
  observer_priority=$(( rt_priority > 10 ? rt_priority - 10 : 1 ))
  if chrt -f "$rt_priority" true 2>/dev/null; then
    priority=([actuator_node]=$((rt_priority + 2)) [rig_sim_node]=$((rt_priority + 1))
              [daq_bridge_node]=$((rt_priority + 2)) [$controller_node]=$rt_priority
              [rig_monitor]=$observer_priority [recorder]=$observer_priority)
  else
    echo "run_rig.sh: no permission for real-time scheduling (root or CAP_SYS_NICE); running" \
         "the realtime graph at normal priority" >&2
  fi
fi
# Lockstep with a controller of the user's own: its writer keeps only what its QoS
# says (a plain rclpy node: the last 10 commands), so a message to an observer lost on
# the way (an observer starved of CPU: rig_monitor, the recorder) can be resent only
# while it is among them; our keep-all writers keep it until every reader has it.
# The lead bound keeps the converter within 9 commands; the observers are given a
# real-time priority instead, so that they take what comes at once (measured beside a
# busy loop, 60 s fig3: rig_monitor lost 4-136 commands in 1 of 3-4 runs at normal
# priority, none in 6 runs with it). They are idle most of the time (rig_monitor looks
# every 5 ms), so the loop loses little.
if [ "$mode" = lockstep ] && [ $own_controller = 0 ] && [ "$rt_priority" -gt 0 ]; then
  observer_priority=$(( rt_priority > 10 ? rt_priority - 10 : 1 ))
  if chrt -f "$observer_priority" true 2>/dev/null; then
    priority=([rig_monitor]=$observer_priority [recorder]=$observer_priority)
  else
    echo "run_rig.sh: notice: no permission for real-time scheduling (root or CAP_SYS_NICE):" \
         "rig_monitor and the recorder may miss commands of $controller_node under load" \
         "(its writer keeps only its last few; the run's check would name them)" >&2
  fi
fi

if [ -n "$timeout_s" ]; then  # whole seconds or more (the loop looks every 0.2 s)
  [[ "$timeout_s" =~ ^[0-9]+([.][0-9]+)?$ ]] && [ "${timeout_s%.*}" -ge 1 ] ||
    die "--timeout must be a number of seconds >= 1, not '$timeout_s'"
fi
if [ -n "$bag" ]; then  # the recorder would fail later, with the run under way
  [ -e "$bag" ] && die "--bag $bag: already exists"
  bag_parent=$(dirname "$bag")
  { mkdir -p "$bag_parent" && mkdir "$bag" && rmdir "$bag"; } 2>/dev/null ||
    die "--bag $bag: cannot create it ($bag_parent is not a writable folder)"
fi
# The scenario with every override, validated, as one ROS params file for all nodes
# (validated before the run's folder exists: a refused run leaves nothing behind).
params_tmp=$(mktemp "${TMPDIR:-/tmp}/rig_params.XXXXXX") || die "cannot write under ${TMPDIR:-/tmp}"
if ! ros2 run rig_core rigctl params --scenario "$scenario" "${rigctl_args[@]}" \
    --ros-file "$params_tmp"; then
  rm -f "$params_tmp"
  exit 2
fi
run_dir="${out_dir:-$(mktemp -d "${TMPDIR:-/tmp}/rig_run.XXXXXX")}"
mkdir -p "$run_dir" || { rm -f "$params_tmp"; die "cannot create $run_dir"; }
mv "$params_tmp" "$run_dir/params.yaml"
daq_args=()
[ -n "$daq_config" ] && daq_args=(-p "daq_config:=$daq_config")
if [ $dry_run = 1 ]; then  # (nothing of it to keep, unless asked with --out)
  dry_args=(--dry-run --params "$run_dir/params.yaml")
  [ -n "$daq_config" ] && dry_args+=(--daq-config "$daq_config")
  ros2 run daq_bridge_node daq_bridge_node "${dry_args[@]}"
  status=$?
  [ -z "$out_dir" ] && rm -rf "$run_dir"
  exit $status
fi

ros_args=(--ros-args --params-file "$run_dir/params.yaml" -p "time_mode:=$mode")
ns_args=()
[ "$namespace" = / ] || ns_args=(-r "__ns:=$namespace")
ros_args+=("${ns_args[@]}")
declare -A start_args=()
launch() {  # launch NAME COMMAND [ARGS...], in its own process group, logging to NAME.log
  [ $interrupted = 0 ] || exit 130
  local name=$1 prefix=() wrapper=()
  shift
  start_args[$name]=$(printf '%q ' "$@")
  [ -n "${priority[$name]:-}" ] && prefix=(chrt -f "${priority[$name]}")
  [ "$name" = live_view ] && prefix=(nice -n "$live_nice")
  # shellcheck disable=SC2206  # the wrapper is a command line: split it into words
  [ -n "${wrap[$name]:-}" ] && wrapper=(${wrap[$name]})
  setsid "${prefix[@]}" "${wrapper[@]}" "$@" >>"$run_dir/$name.log" 2>&1 </dev/null &
  [ -z "${pid[$name]:-}" ] && order+=("$name")
  pid[$name]=$!
}
start() {  # start NAME PACKAGE EXECUTABLE [ros args...]: `ros2 run` with the run's ros args
  local name=$1 package=$2 executable=$3
  shift 3
  launch "$name" ros2 run "$package" "$executable" "${ros_args[@]}" "$@"
}
respawnable() { [ $respawn = 1 ] && { [ "$1" = "$controller_node" ] || [ "$1" = actuator_node ]; }; }
# With the observer the controller reads /rig/motor_torque too, and publishes
# /rig/bit_estimate.
observer=0
grep -q "controller.bit_speed_source: observer" "$run_dir/params.yaml" && observer=1
# The graph's topics (rig_core.topics, their one home): readers each topic must have
# before its writer starts, the one writer each is taken from, the run's nodes, and
# what the recorder records.
graph_args=(--plant "$plant" --mode "$mode" --controller-node "$controller_node"
            --namespace "$namespace")
[ -n "$bag" ] && graph_args+=(--recorder)
[ $observer = 1 ] && graph_args+=(--bit-observer)
graph=$(ros2 run rig_core rig_topics "${graph_args[@]}") || die "rig_topics failed"
eval "$graph"  # readers, writers, run_nodes, recorded_topics, recorder_clock_remap
if [ -n "$bag" ]; then
  revision=$(git -C "$root" describe --always --dirty 2>/dev/null || echo unknown)
  read -r -a topics <<<"$recorded_topics"
  record_args=(-o "$bag" --custom "scenario=$scenario" --custom "time_mode=$mode"
               --custom "revision=$revision" --custom-file "parameters=$run_dir/params.yaml"
               --report "$run_dir/recorder.report.json")
  # realtime: an observer (see above); lockstep: lossless, it may only slow the run
  [ "$mode" = realtime ] && record_args+=(--best-effort)
  # lockstep: log times are sim time, so that a replay runs at the rig's own pace
  [ "$mode" = lockstep ] && record_args+=(--use-sim-time --log-time stamp)
  record_args+=(--topics "${topics[@]}")
  # in the rig's namespace (its report names the topics as the contract does), its
  # sim time from the rig's clock
  [ "$namespace" = / ] || record_args+=(--ros-args "${ns_args[@]}" -r "$recorder_clock_remap")
  [ $interrupted = 0 ] || exit 130
  recorder_prefix=()
  [ -n "${priority[recorder]:-}" ] && recorder_prefix=(chrt -f "${priority[recorder]}")
  setsid "${recorder_prefix[@]}" ros2 run rig_bag record "${record_args[@]}" \
    >"$run_dir/recorder.log" 2>&1 </dev/null &
  pid[recorder]=$!
  order+=(recorder)
fi
report() { echo "report_path:=$run_dir/$1.report.json"; }
# The live view first, so that it sees the whole run; the loop does not wait for it
# (nor count it as a reader: rig_ros.node_main), but a view asked for and not there is
# refused before the loop starts. It has no entry in $priority (see live_nice).
if [ $live = 1 ]; then
  live_args=()
  [ -n "$live_port" ] && live_args+=(-p "port:=$live_port")
  [ -n "$live_address" ] && live_args+=(-p "address:=$live_address")
  start live_view rig_live_view live_view "${live_args[@]}"
  live_url=""
  for t in $(seq 300); do  # (30 s: it says where it listens once it does)
    live_url=$(sed -n 's/.*live view at \(ws:[^ ]*\).*/\1/p' "$run_dir/live_view.log" \
               2>/dev/null)
    [ -n "$live_url" ] || ! alive live_view || [ $interrupted = 1 ] && break
    sleep 0.1
  done
  if [ -z "$live_url" ]; then
    [ $interrupted = 1 ] && exit 130
    echo "run_rig.sh: failed: live_view did not start; no node of the loop was started" >&2
    tail -n 5 "$run_dir/live_view.log" 2>/dev/null | sed "s/^/  live_view: /" >&2
    code=1
    alive live_view || { wait "${pid[live_view]}"; [ $? = 2 ] && code=2; }  # (a bad parameter)
    exit $code
  fi
  echo "run_rig.sh: live view at $live_url (Foxglove: Open connection -> Foxglove WebSocket)" >&2
fi
start rig_monitor rig_ros rig_monitor -p "scenario:=$scenario" \
  -p "metrics_path:=$run_dir/metrics.json" -p "samples_path:=$run_dir/samples.csv" \
  -p "expected_writers:=$writers" -p "run_nodes:=$run_nodes" -p "$(report rig_monitor)"
if [ "$plant" = sim ]; then
  start actuator_node actuator_node actuator_node -p "expected_readers:=$readers" \
    -p "expected_writers:=$writers" -p "$(report actuator_node)"
fi
# The controller. Ours takes the run's node settings and reports; one of the user's
# gets the run's ROS arguments alone (a plain rclpy node ignores the parameters it does
# not declare; our nodes' settings are not its business).
lead_args=()
[ -n "$answer_timeout" ] && lead_args+=(-p "answer_timeout_s:=$answer_timeout")
if [ $own_controller = 1 ]; then
  start "$controller_node" "$controller_pkg" "$controller_exe" -p "expected_readers:=$readers" \
    -p "expected_writers:=$writers" -p "$(report "$controller_node")"
else
  if [ -n "$controller_cmd" ]; then  # a command line: the shell splits it, as typed
    launch "$controller_node" bash -c "exec $controller_cmd \"\$@\"" "$controller_node" \
      "${ros_args[@]}"
  else
    start "$controller_node" "$controller_pkg" "$controller_exe"
  fi
  # A plain controller reads with the default QoS, keep-last 10: at most
  # max_lead_samples + 1 samples are out unanswered at a time (rig_sim_node), 9 here,
  # so that none is overwritten before it is read. (smc_controller_node reads keep-all
  # and keeps 50: with 8, its fig8a lockstep RTF fell from 47 to 38, median of 5
  # interleaved runs.)
  lead_args+=(-p "max_lead_samples:=8")
  # and a controller of one's own that never answers ends the run naming the sample
  [ -z "$answer_timeout" ] && lead_args+=(-p "answer_timeout_s:=30.0")
  [ "$plant" = daq ] && echo "run_rig.sh: notice: with --plant daq, daq_bridge_node does not" \
    "hold its start for $controller_node's writer (actuator_node does): a controller that" \
    "publishes before it is matched may lose its first commands" >&2
fi
if [ "$plant" = sim ]; then
  start rig_sim_node rig_sim_node rig_sim_node -p "expected_readers:=$readers" \
    -p "expected_writers:=$writers" -p "$(report rig_sim_node)" "${lead_args[@]}"
else
  start daq_bridge_node daq_bridge_node daq_bridge_node -p "expected_readers:=$readers" \
    -p "expected_writers:=$writers" -p "$(report daq_bridge_node)" -p autostart:=false \
    "${daq_args[@]}"
fi
echo "run_rig.sh: $scenario, $mode, plant $plant, ROS_DOMAIN_ID=$ROS_DOMAIN_ID," \
  "namespace $namespace; logs in $run_dir" >&2

# The run ends when the plant has run every sample (it stops itself) or is stopped
# (Ctrl-C, --timeout); any other node that stops before is a failure (rig_monitor may
# stop once it has everything, in lockstep).
failed=()
respawned=()
started_s=$SECONDS
# The bridge is a managed (lifecycle) node: this script configures it (the DAQ opens,
# the safe torque is written), then activates it (its run starts once its readers and
# the controller's writer are matched), with `ros2 lifecycle set`: the ROS 2
# installation's, or the fallback's. The CLI says "Transitioning failed" with exit 0:
# its words decide. "Node not found" while the node is still starting: asked again.
LIFECYCLE_TIMEOUT_S=60  # wall s for one transition, the node's start included
LIFECYCLE_RETRY_S=0.5
lifecycle_set() {  # lifecycle_set TRANSITION: true once the bridge took it
  local out deadline=$((SECONDS + LIFECYCLE_TIMEOUT_S))
  while alive daq_bridge_node && [ $interrupted = 0 ]; do
    out=$(timeout -s INT "$LIFECYCLE_TIMEOUT_S" ros2 lifecycle set "$bridge_node" "$1" 2>&1)
    echo "ros2 lifecycle set $bridge_node $1: ${out:-no answer}" >>"$run_dir/lifecycle.log"
    case "$out" in
      *"Transitioning successful"*) return 0 ;;
      *"Node not found"*) [ $SECONDS -lt $deadline ] || break; sleep "$LIFECYCLE_RETRY_S" ;;
      *) break ;;
    esac
  done
  [ $interrupted = 0 ] && alive daq_bridge_node &&
    echo "run_rig.sh: ros2 lifecycle set $bridge_node $1: ${out:-no answer}" >&2
  return 1
}
if [ "$plant" = daq ]; then
  for transition in configure activate; do
    lifecycle_set "$transition" && continue
    [ $interrupted = 0 ] && alive daq_bridge_node &&
      failed+=("daq_bridge_node (ros2 lifecycle set $bridge_node $transition: not done)")
    break
  done
fi
while alive "$plant_node"; do
  for name in "${order[@]}"; do
    [ "$name" = "$plant_node" ] && continue
    if [ -n "${pid[$name]:-}" ] && ! alive "$name"; then
      wait "${pid[$name]}"
      code=$?
      if [ "$name" = live_view ]; then  # a viewer: the run goes on without it (failed at the end)
        viewer_failure="live_view (exit $code during the run; the run went on without it)"
        echo "run_rig.sh: $viewer_failure" >&2
        pid[$name]=""
        continue
      fi
      if respawnable "$name" && [ $interrupted = 0 ]; then
        echo "run_rig.sh: $name exited $code; restarting it (--respawn)" >&2
        respawned+=("$name")
        eval "launch $name ${start_args[$name]}"
        continue
      fi
      if [ "$name" != rig_monitor ] || [ "$code" != 0 ]; then
        failed+=("$name (exit $code)")
      fi
      pid[$name]=""
    fi
  done
  if [ ${#failed[@]} -gt 0 ] || [ $interrupted = 1 ]; then break; fi
  if [ -n "$timeout_s" ] && [ $((SECONDS - started_s)) -ge "${timeout_s%.*}" ]; then
    failed+=("timeout after ${timeout_s} s"); break
  fi
  sleep 0.2
done
# The plant's exit now: a plant that failed ends a run that the observers will never
# see whole (nothing below waits for them to catch up).
[ -n "${pid[$plant_node]:-}" ] && ! alive "$plant_node" && reap "$plant_node"
# A controller of the user's own does not wait, when stopped, until its readers have
# acknowledged what it sent (ours do): in lockstep give the observers time to catch
# up first. rig_monitor stops by itself once it has every sample, command and torque
# (and the recorder gets them from the same writers meanwhile).
if [ $own_controller = 0 ] && [ "$mode" = lockstep ] && [ ${#failed[@]} = 0 ] &&
   [ $interrupted = 0 ] && ! alive "$plant_node"; then
  for t in $(seq 100); do
    alive rig_monitor && alive "$controller_node" && [ $interrupted = 0 ] || break
    sleep 0.1
  done
  [ -n "$bag" ] && sleep 0.5
fi
# Stop every node, writers before their readers (see stop): each waits until its
# readers have acknowledged what it sent, so the observers get everything there is.
stop
for name in "${order[@]}"; do
  [ -n "${pid[$name]:-}" ] && reap "$name"
done

# The run's check: what every node sent and received, topic by topic.
check=(ros2 run rig_core rigctl run-check "$run_dir" --time-mode "$mode" --plant "$plant"
       --controller-node "$controller_node")
[ $own_controller = 0 ] && check+=(--foreign-controller)
[ -n "$bag" ] && [ -d "$bag" ] && check+=(--bag "$bag")
[ $interrupted = 1 ] && check+=(--interrupted)
for name in "${respawned[@]}"; do check+=(--respawned "$name"); done  # once per restart
# ... and the metrics, merged with the plant's realtime statistics and the check's
# result (one process for both: each costs ~0.4 s of start-up)
if [ -f "$run_dir/metrics.json" ]; then
  check+=(--summary "$run_dir/metrics.json")
  [ -f "$run_dir/$plant_node.report.json" ] && check+=("$run_dir/$plant_node.report.json")
  [ $json = 1 ] && check+=(--json)
else
  failed+=("rig_monitor wrote no metrics")
fi
"${check[@]}"
check_code=$?
[ -n "$viewer_failure" ] && failed+=("$viewer_failure")
if [ ${#failed[@]} -gt 0 ]; then
  for f in "${failed[@]}"; do
    echo "run_rig.sh: failed: $f" >&2
    name=${f%% *}
    [ -f "$run_dir/$name.log" ] && tail -n 5 "$run_dir/$name.log" | sed "s/^/  $name: /" >&2
  done
  exit 1
fi
[ $interrupted = 1 ] && exit 130
[ $check_code = 0 ] || exit "$check_code"
exit 0
