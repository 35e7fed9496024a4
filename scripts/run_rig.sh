#!/usr/bin/env bash
# Run the rig's node graph: every node with `ros2 run`, in the background, with the
# scenario's parameters; wait for the run to end; stop every process it started;
# print the run's metrics, computed from what went over the topics.
usage() {
  cat <<'EOF'
usage: scripts/run_rig.sh [--scenario NAME] [--params FILE] [--set section.key=value ...]
                          [--duration S] [--realtime] [--bag DIR] [--plant sim|daq]
                          [--daq-config FILE] [--dry-run] [--respawn] [--wrap NODE=COMMAND]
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
                    scheduling). Needs root or CAP_SYS_NICE, else normal with a notice
  --bag DIR         record every /rig topic, /clock and the controller's internals into
                    a rosbag2 (MCAP) bag DIR, described by its scenario and parameters
  --plant sim|daq   sim (default): rig_sim_node and actuator_node; daq: daq_bridge_node
                    in their place (the real rig through NI-DAQmx, or the core's model as
                    mock hardware, as its DAQ config says); nothing else changes
  --daq-config FILE the DAQ bridge's hardware configuration (default: daq_bridge_node's
                    config/daq.yaml)
  --dry-run         with --plant daq: open the DAQ channels, print one scaled sample,
                    write nothing, and exit (no node is started)
  --respawn         restart smc_controller_node or actuator_node when it dies (as
                    launch's respawn does); lockstep pauses meanwhile and resumes
  --wrap NODE=CMD   start NODE under CMD, e.g. --wrap "smc_controller_node=ip netns exec
                    ctl" (another network namespace) or a remote shell; repeatable

Lockstep ends after the simulated duration; realtime after the wall time or Ctrl-C.
Discovery is localhost-only and the domain id is this run's own unless
ROS_AUTOMATIC_DISCOVERY_RANGE / ROS_DOMAIN_ID are set. Exit status: 0 when every
node ran and stopped cleanly, 1 if one failed, 2 on a bad option or parameter.
EOF
}

set -uo pipefail
# Signals first: whatever was started gets stopped, whenever this script ends.
interrupted=0
declare -A pid=()
order=()
trap 'interrupted=1' INT TERM
trap 'stop' EXIT
alive() { kill -0 "${pid[$1]}" 2>/dev/null; }
stop_group() {  # SIGINT the named processes' groups, then SIGKILL what ignores it
  local name t any
  for name in "$@"; do alive "$name" && kill -INT -- "-${pid[$name]}" 2>/dev/null; done
  for t in $(seq 150); do
    any=0
    for name in "$@"; do alive "$name" && any=1; done
    [ $any = 0 ] && return
    sleep 0.1
  done
  for name in "$@"; do
    alive "$name" && { echo "run_rig.sh: $name ignored SIGINT; killing it" >&2; kill -KILL -- "-${pid[$name]}" 2>/dev/null; }
  done
}
stop() {  # every node, then the recorder: it must outlive every writer it records
  local nodes=() name
  for name in "${order[@]}"; do [ "$name" != recorder ] && nodes+=("$name"); done
  stop_group "${nodes[@]}"
  [ -n "${pid[recorder]:-}" ] && stop_group recorder
}

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
die() { echo "run_rig.sh: $*" >&2; exit 2; }
need() { [ $# -ge 2 ] && [ -n "$2" ] || die "$1 needs a value"; }

scenario=fig3 duration="" mode=lockstep bag="" plant=sim json=0 out_dir="" timeout_s="" rt_priority=50
daq_config="" dry_run=0 respawn=0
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
    --wrap) need "$@"; [[ "$2" == *=* ]] || die "--wrap needs NODE=COMMAND, not '$2'"
            wrap[${2%%=*}]=${2#*=}; shift 2 ;;
    --json) json=1; shift ;;
    --out) need "$@"; out_dir=$2; shift 2 ;;
    --timeout) need "$@"; timeout_s=$2; shift 2 ;;
    --rt-priority) need "$@"; rt_priority=$2; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) usage >&2; die "unknown option $1" ;;
  esac
done
case "$plant" in
  sim) plant_node=rig_sim_node ;;
  daq) plant_node=daq_bridge_node ;;
  *) die "--plant must be sim or daq, not '$plant'" ;;
esac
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
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( $$ % 100 + 1 ))}"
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
declare -A priority=()
if [ "$mode" = realtime ] && [ "$rt_priority" -gt 0 ]; then
  if chrt -f "$rt_priority" true 2>/dev/null; then
    priority=([actuator_node]=$((rt_priority + 2)) [rig_sim_node]=$((rt_priority + 1))
              [daq_bridge_node]=$((rt_priority + 2)) [smc_controller_node]=$rt_priority)
  else
    echo "run_rig.sh: no permission for real-time scheduling (root or CAP_SYS_NICE); running" \
         "the realtime graph at normal priority" >&2
  fi
fi

run_dir="${out_dir:-$(mktemp -d "${TMPDIR:-/tmp}/rig_run.XXXXXX")}"
mkdir -p "$run_dir" || die "cannot create $run_dir"
# The scenario with every override, validated, as one ROS params file for all nodes.
ros2 run rig_core rigctl params --scenario "$scenario" "${rigctl_args[@]}" \
  --ros-file "$run_dir/params.yaml" || exit 2
daq_args=()
[ -n "$daq_config" ] && daq_args=(-p "daq_config:=$daq_config")
if [ $dry_run = 1 ]; then
  dry_args=(--dry-run --params "$run_dir/params.yaml")
  [ -n "$daq_config" ] && dry_args+=(--daq-config "$daq_config")
  ros2 run daq_bridge_node daq_bridge_node "${dry_args[@]}"
  exit $?
fi

ros_args=(--ros-args --params-file "$run_dir/params.yaml" -p "time_mode:=$mode")
declare -A start_args=()
start() {  # start NAME PACKAGE EXECUTABLE [ros args...], in its own process group
  [ $interrupted = 0 ] || exit 130
  local name=$1 package=$2 executable=$3 prefix=() wrapper=()
  shift 3
  start_args[$name]=$(printf '%q ' "$package" "$executable" "$@")
  [ -n "${priority[$name]:-}" ] && prefix=(chrt -f "${priority[$name]}")
  # shellcheck disable=SC2206  # the wrapper is a command line: split it into words
  [ -n "${wrap[$name]:-}" ] && wrapper=(${wrap[$name]})
  setsid "${prefix[@]}" "${wrapper[@]}" ros2 run "$package" "$executable" "${ros_args[@]}" "$@" \
    >>"$run_dir/$name.log" 2>&1 </dev/null &
  [ -z "${pid[$name]:-}" ] && order+=("$name")
  pid[$name]=$!
}
respawnable() { [ $respawn = 1 ] && { [ "$1" = smc_controller_node ] || [ "$1" = actuator_node ]; }; }
# With the observer the controller reads /rig/motor_torque too, and publishes
# /rig/bit_estimate.
observer=0
grep -q "controller.bit_speed_source: observer" "$run_dir/params.yaml" && observer=1
# Readers each topic must have before its publisher starts: its consumer in the loop,
# rig_monitor, the recorder; /clock also feeds the sim time of three nodes.
observers=1
if [ -n "$bag" ]; then
  observers=2
  [ -e "$bag" ] && die "--bag $bag: already exists"
  mkdir -p "$(dirname "$bag")" || die "--bag $bag: cannot create its folder"
  revision=$(git -C "$root" describe --always --dirty 2>/dev/null || echo unknown)
  topics=(/rig/encoders /rig/bit_load /rig/torque_command /rig/motor_torque
          /rig/controller_state)
  [ "$plant" = daq ] && topics+=(/diagnostics)  # the bridge's watchdog and limits
  [ $observer = 1 ] && topics+=(/rig/bit_estimate)
  record_args=(-o "$bag" --custom "scenario=$scenario" --custom "time_mode=$mode"
               --custom "revision=$revision" --custom-file "parameters=$run_dir/params.yaml")
  # lockstep: log times are sim time, so that a replay runs at the rig's own pace
  [ "$mode" = lockstep ] && { topics+=(/clock); record_args+=(--use-sim-time); }
  record_args+=(--topics "${topics[@]}")
  [ $interrupted = 0 ] || exit 130
  setsid ros2 run rig_bag record "${record_args[@]}" >"$run_dir/recorder.log" 2>&1 </dev/null &
  pid[recorder]=$!
  order+=(recorder)
fi
# (the DAQ bridge is both the simulator and the converter: no node reads its motor
# torque but the observers, and /clock has one reader fewer)
in_loop=1; [ "$plant" = daq ] && in_loop=0
readers="/rig/encoders=$((1 + observers)),/rig/torque_command=$((1 + observers))"
readers+=",/rig/motor_torque=$((in_loop + observer + observers)),/rig/bit_load=$((observers - 1))"
readers+=",/rig/controller_state=$((observers - 1)),/clock=$((2 + in_loop + observers - 1))"
readers+=",/rig/bit_estimate=$((observers - 1))"
start rig_monitor rig_ros rig_monitor -p "scenario:=$scenario" \
  -p "metrics_path:=$run_dir/metrics.json" -p "samples_path:=$run_dir/samples.csv"
if [ "$plant" = sim ]; then
  start actuator_node actuator_node actuator_node -p "expected_readers:=$readers"
fi
start smc_controller_node smc_controller_node smc_controller_node -p "expected_readers:=$readers"
if [ "$plant" = sim ]; then
  start rig_sim_node rig_sim_node rig_sim_node -p "expected_readers:=$readers" \
    -p "report_path:=$run_dir/realtime.json"
else
  start daq_bridge_node daq_bridge_node daq_bridge_node -p "expected_readers:=$readers" \
    -p "report_path:=$run_dir/daq_bridge.json" "${daq_args[@]}"
fi
echo "run_rig.sh: $scenario, $mode, plant $plant, ROS_DOMAIN_ID=$ROS_DOMAIN_ID; logs in $run_dir" >&2

# The run ends when the monitor has seen the last sample (lockstep) or after the wall
# time (realtime, the simulator stops itself); a node that stops before is a failure.
failed=()
started_s=$SECONDS
while alive rig_monitor; do
  for name in "${order[@]}"; do
    [ "$name" = rig_monitor ] && continue
    if ! alive "$name"; then
      wait "${pid[$name]}"
      code=$?
      if respawnable "$name" && [ $interrupted = 0 ]; then
        echo "run_rig.sh: $name exited $code; restarting it (--respawn)" >&2
        eval "start $name ${start_args[$name]}"
        continue
      fi
      if [ "$name" != "$plant_node" ] || [ "$code" != 0 ]; then
        failed+=("$name (exit $code)")
      fi
    fi
  done
  if [ ${#failed[@]} -gt 0 ] || [ $interrupted = 1 ]; then break; fi
  if [ -n "$timeout_s" ] && [ $((SECONDS - started_s)) -ge "${timeout_s%.*}" ]; then
    failed+=("timeout after ${timeout_s} s"); break
  fi
  sleep 0.2
done
# Stopping the simulator (or the bridge) first lets the monitor measure what ran.
if alive "$plant_node"; then kill -INT -- "-${pid[$plant_node]}" 2>/dev/null; sleep 0.5; fi
if alive rig_monitor; then kill -INT -- "-${pid[rig_monitor]}" 2>/dev/null; fi
for t in $(seq 50); do alive rig_monitor || break; sleep 0.1; done
stop
for name in "${order[@]}"; do
  wait "${pid[$name]}" 2>/dev/null
  code=$?
  # 130 = ended by our SIGINT, which is how the controller and converter stop
  if [ "$code" != 0 ] && [ "$code" != 130 ] && [ "$code" != 127 ]; then
    case " ${failed[*]} " in *" $name "*) ;; *) failed+=("$name (exit $code)") ;; esac
  fi
done

if [ -f "$run_dir/metrics.json" ]; then
  summary=(ros2 run rig_core rigctl summary "$run_dir/metrics.json")
  [ -f "$run_dir/realtime.json" ] && summary+=("$run_dir/realtime.json")
  [ -f "$run_dir/daq_bridge.json" ] && summary+=("$run_dir/daq_bridge.json")
  [ $json = 1 ] && summary+=(--json)
  "${summary[@]}"
else
  failed+=("rig_monitor wrote no metrics")
fi
if [ ${#failed[@]} -gt 0 ]; then
  for f in "${failed[@]}"; do
    echo "run_rig.sh: failed: $f" >&2
    name=${f%% *}
    [ -f "$run_dir/$name.log" ] && tail -n 5 "$run_dir/$name.log" | sed "s/^/  $name: /" >&2
  done
  exit 1
fi
[ $interrupted = 1 ] && exit 130
exit 0
