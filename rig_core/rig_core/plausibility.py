"""The plausibility limits (``limits.*``) as one rule for every place that applies
them. A speed or torque beyond them, or not finite, is not a rig's: the graph's
readers reject such a message (rig_ros.contract), and an offline run whose samples
leave them fails (rigctl simulate, sweep, reproduce), as the same run would in the
graph.
"""

import math

import numpy as np


def _beyond(value, limit, what, unit, key):
    if not math.isfinite(value):
        return f"a non-finite {what} ({value})"
    if abs(value) > limit:
        return f"a {what} of {value:g} {unit}, beyond {key} = {limit:g} {unit}"
    return None


def speed_problem(speed_rad_s, limits):
    """What is wrong with a speed, or None. ``limits``: LimitsParams."""
    return _beyond(speed_rad_s, limits.max_speed_rad_s, "speed", "rad/s",
                   "limits.max_speed_rad_s")


def torque_problem(torque_nm, limits):
    """What is wrong with a torque, or None."""
    return _beyond(torque_nm, limits.max_torque_nm, "torque", "N m", "limits.max_torque_nm")


# Columns of a run checked against the limits, as the graph's readers check them:
# the encoders' speeds (controller), the command (converter), the applied torque
# (simulator; the observer-fed controller).
CHECKED_COLUMNS = (("omega_t_rad_s", speed_problem), ("omega_b_rad_s", speed_problem),
                   ("command_torque_nm", torque_problem), ("motor_torque_nm", torque_problem))


def trajectory_problems(run, limits):
    """One sentence per checked column of a run (rig_core.study.simulate.Trajectory) that
    leaves the limits: the first offending sample, its time and how many there are."""
    problems = []
    for column, problem_of in CHECKED_COLUMNS:
        values = np.asarray(getattr(run, column), dtype=float)
        limit = limits.max_speed_rad_s if problem_of is speed_problem else limits.max_torque_nm
        bad = np.flatnonzero(~(np.abs(values) <= limit))  # (NaN compares false)
        if bad.size:
            first = int(bad[0])
            problems.append(f"{column}: {problem_of(float(values[first]), limits)} at "
                            f"t = {float(run.time_s[first]):g} s ({bad.size} of {values.size} "
                            "samples); the node graph would reject it")
    return problems
