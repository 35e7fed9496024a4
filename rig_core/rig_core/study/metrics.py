"""Metrics of a run, from its samples alone (so a bag gives the same numbers).

Amplitude A = max(w_b) - min(w_b) over a window; VRF = A_c / A_un x 100 with A_un
the uncontrolled (fig3) amplitude of the same rig. A sample is "stuck" when the bit
speed is zero: the simulator sets it exactly to 0 in the stick phase.
"""

import math

import numpy as np

# A bit slower than this (rad/s) counts as stuck; far below any slip speed sampled.
STUCK_SPEED_RAD_S = 1e-9


def window_mask(time_s, window_s):
    """Samples with start <= t <= end (a sample's stamp is exact to ~1e-12 s)."""
    start, end = window_s
    slack = 1e-9
    return (time_s >= start - slack) & (time_s <= end + slack)


def stick_slip_period(time_s, stuck):
    """Mean time between successive stick onsets, or None with fewer than two."""
    onsets = np.flatnonzero(stuck[1:] & ~stuck[:-1]) + 1
    if len(onsets) < 2:
        return None
    return float((time_s[onsets[-1]] - time_s[onsets[0]]) / (len(onsets) - 1))


def vrf_percent(amplitude, reference_amplitude):
    """VRF = A_c / A_un x 100, or None without a positive reference."""
    if reference_amplitude is None or not reference_amplitude > 0:
        return None
    return float(100.0 * amplitude / reference_amplitude)


def run_metrics(time_s, omega_b, motor_torque_nm, window_s, reference_amplitude=None):
    """The metric set of ``rigctl simulate --json`` over a window of samples.

    The window is clipped to the run; a run that ends before the window starts is
    measured whole. ``window_s`` in the result is the window actually used.
    """
    time_s = np.asarray(time_s, dtype=float)
    omega_b = np.asarray(omega_b, dtype=float)
    motor_torque_nm = np.asarray(motor_torque_nm, dtype=float)
    window = (float(window_s[0]), min(float(window_s[1]), float(time_s[-1])))
    inside = window_mask(time_s, window)
    if not inside.any():
        # A run shorter than its scenario's window: measure all of it (window_s says so).
        window = (float(time_s[0]), float(time_s[-1]))
        inside = window_mask(time_s, window)
    t, w, torque = time_s[inside], omega_b[inside], motor_torque_nm[inside]
    stuck = np.abs(w) <= STUCK_SPEED_RAD_S
    amplitude = float(w.max() - w.min())
    return {
        "window_s": [float(window[0]), float(window[1])],
        "samples_in_window": int(inside.sum()),
        "amplitude_rad_s": amplitude,
        "mean_bit_velocity_rad_s": float(w.mean()),
        "min_bit_velocity_rad_s": float(w.min()),
        "max_bit_velocity_rad_s": float(w.max()),
        "stuck_fraction": float(stuck.mean()),
        "stick_slip_period_s": stick_slip_period(t, stuck),
        "reference_amplitude_rad_s": reference_amplitude,
        "vrf_percent": vrf_percent(amplitude, reference_amplitude),
        "mean_motor_torque_nm": float(torque.mean()),
        "peak_motor_torque_nm": float(torque.max()),
        "final_bit_velocity_rad_s": float(omega_b[-1]),
        "final_motor_torque_nm": float(motor_torque_nm[-1]),
    }


def json_safe(value):
    """NaN/inf are not JSON: report them as null."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    return value
