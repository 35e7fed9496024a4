"""What the rig's sensors make of the motion: quadrature encoder counts and the
velocity a DAQ derives from them, load-cell noise, and linear (volts to units)
scaling.

The DAQ bridge reads counts and volts through these, and the simulator's sensor model
(``sensors.model: daq``) quantises through the same functions, so that both see the
rig one way:

    counts_k  = floor(th_k / q),  q = 2 pi / (pulses per rev x edges per pulse)
    th~_k     = q counts_k
    w~_k      = (th~_k - th~_{k-W}) / (W h)       (th~ before the first sample: th~_0)

With ``sensors.model: ideal`` (the default) the topics carry the exact states.
"""

import math
from typing import NamedTuple

import numpy as np

from rig_core._jit import direct, njit

# Edges counted per pulse (line) of a quadrature encoder, by decoding type.
EDGES_PER_PULSE = {"X1": 1, "X2": 2, "X4": 4}


def counts_per_revolution(pulses_per_rev, decoding="X4"):
    """Counts of one revolution: pulses per revolution x edges counted per pulse."""
    return pulses_per_rev * EDGES_PER_PULSE[decoding]


@njit
def counts_to_angle_rad(counts, counts_per_rev):
    """Angle (rad) of an encoder count."""
    return counts * (2.0 * math.pi / counts_per_rev)


@njit
def angle_to_counts(angle_rad, counts_per_rev):
    """The count an encoder shows at an angle: whole counts, rounded down."""
    return math.floor(angle_rad * counts_per_rev / (2.0 * math.pi))


@njit
def difference_velocity(angle_rad, previous_angle_rad, sample_period_s):
    """Velocity (rad/s) as a DAQ derives it: the backward difference of two angle
    samples one period apart (quantised to 2 pi / (counts_per_rev h))."""
    return (angle_rad - previous_angle_rad) / sample_period_s


def linear(volts, units_per_volt, offset):
    """A linear sensor or actuator scale: units = units_per_volt * volts + offset."""
    return units_per_volt * volts + offset


class EncoderModel(NamedTuple):
    """The encoders in the form the kernels use."""

    quantised: bool          # False: exact angles and speeds (sensors.model ideal)
    counts_per_rev: float    # counts of one revolution (pulses x decoding edges)
    window_samples: int      # velocity from counts this many periods apart


def new_angle_history(window_samples):
    """Measured angles of the last W samples, [top, bit] x W; the first sample fills it."""
    return np.full((2, max(int(window_samples), 1)), np.nan)


@njit
def window_velocity(angle_rad, history, row, sample, sample_period_s):
    """Velocity (rad/s) from the angle now and the one W = history.shape[1] samples
    before (before the first sample: where it started); ``history[row]``
    (new_angle_history) is updated in place, one call per sample in order."""
    window = history.shape[1]
    slot = sample % window
    oldest = history[row, slot]
    if math.isnan(oldest):
        history[row, :] = angle_rad
        oldest = angle_rad
    history[row, slot] = angle_rad
    return difference_velocity(angle_rad, oldest, window * sample_period_s)


@njit
def _encoder(angle_rad, speed_rad_s, history, row, sample, model, sample_period_s):
    if not model.quantised:
        return angle_rad, speed_rad_s
    measured = counts_to_angle_rad(angle_to_counts(angle_rad, model.counts_per_rev),
                                   model.counts_per_rev)
    return measured, window_velocity(measured, history, row, sample, sample_period_s)


@njit
def measure_encoders(theta_t, theta_b, omega_t, omega_b, history, sample, model,
                     sample_period_s):
    """(th_t, th_b, w_t, w_b) as the encoders give them at sample index ``sample``;
    ``history`` (new_angle_history) is updated in place, one call per sample in order."""
    th_t, w_t = _encoder(theta_t, omega_t, history, 0, sample, model, sample_period_s)
    th_b, w_b = _encoder(theta_b, omega_b, history, 1, sample, model, sample_period_s)
    return th_t, th_b, w_t, w_b


class Instruments:
    """The sensor model of one run, for the simulator node and the DAQ bridge's model
    backend: encoders as above, the load cell with Gaussian noise (seeded, so that a
    run is repeatable)."""

    def __init__(self, params):
        self.params = params
        self.encoders = encoder_model(params)
        self.history = new_angle_history(self.encoders.window_samples)
        self.daq = params.sensors.model == "daq"
        self.noise = np.random.default_rng(int(params.sensors.noise_seed))
        self.sample = 0
        # the kernel, loaded now, called without numba's dispatch (_jit.direct)
        self.measure_encoders = direct(measure_encoders, 0.0, 0.0, 0.0, 0.0,
                                       new_angle_history(self.encoders.window_samples), 0,
                                       self.encoders, 1.0)

    def read(self, state, torque_on_bit_nm, weight_on_bit_n):
        """(th_t, th_b, w_t, w_b, W_b, T_b) as measured; one call per sample, in order."""
        s = self.params.sensors
        encoders = self.measure_encoders(state.theta_t, state.theta_b, state.omega_t,
                                         state.omega_b, self.history, self.sample,
                                         self.encoders, self.params.run.sample_period_s)
        self.sample += 1
        if self.daq:
            weight_on_bit_n += self.noise.normal(0.0, s.load_cell_force_noise_n)
            torque_on_bit_nm += self.noise.normal(0.0, s.load_cell_torque_noise_nm)
        return (*encoders, weight_on_bit_n, torque_on_bit_nm)


def encoder_model(params):
    s = params.sensors
    return EncoderModel(quantised=s.model == "daq",
                        counts_per_rev=float(counts_per_revolution(int(s.encoder_pulses_per_rev),
                                                                   s.encoder_decoding)),
                        window_samples=int(s.velocity_window_samples))
