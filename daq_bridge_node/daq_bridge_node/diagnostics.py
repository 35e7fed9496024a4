"""The DAQ bridge's /diagnostics status: error while the watchdog holds the safe
torque, warning once commands were clamped or refused or samples were late."""

from rig_ros.diagnostics import status_array


def diagnostics_msg(node, state):
    if state["watchdog_tripped"]:
        level, message = "error", "watchdog: no torque command, safe torque written"
    elif state["refused_commands"] or state["clamped_commands"] or state["late_hardware_samples"]:
        level, message = "warn", "commands refused or clamped, or samples late (see values)"
    else:
        level, message = "ok", "running"
    return status_array(node, level, message, state, hardware_id=state["backend"])
