"""Frequency-converter emulator (paper, Sec. 6, Fig. 5-6).

    T_t(t) = min(T_max, max(T_min, T_c(t - tau)))

tau is a transport delay (0.40 s on the rig) and T_min the torque the motor gives
when the delayed input is zero (22.62 N m); T_max is the motor's capacity, off by
default. The emulator is digital: the delay is a whole number of samples, kept in a
ring buffer that starts full of the open-loop torque, so before any command is
older than tau the converter holds the open-loop torque. Delay 0 and no limits is
the ideal actuator of Fig. 4.
"""

import math
from typing import NamedTuple

import numpy as np

from rig_core._jit import njit


class ConverterModel(NamedTuple):
    """The converter in the form the kernel uses; limits are +-inf when off."""

    delay_samples: int     # transport delay, samples
    min_torque_nm: float   # floor T_min, N m (-inf: none)
    max_torque_nm: float   # ceiling T_max, N m (+inf: none)


def converter_model(delay_s, min_torque_nm, max_torque_nm, sample_period_s):
    """Kernel form of the converter; None limits mean none. The delay is rounded
    to whole samples (the parameter loader rejects delays that are not)."""
    return ConverterModel(
        delay_samples=int(round(delay_s / sample_period_s)),
        min_torque_nm=-math.inf if min_torque_nm is None else float(min_torque_nm),
        max_torque_nm=math.inf if max_torque_nm is None else float(max_torque_nm))


def new_delay_line(model, initial_torque_nm):
    """Delay line full of the torque the converter holds before any command."""
    return np.full(max(model.delay_samples, 1), initial_torque_nm, dtype=np.float64)


@njit
def saturate(torque_nm, model):
    """T_t = min(T_max, max(T_min, T))."""
    return min(model.max_torque_nm, max(model.min_torque_nm, torque_nm))


@njit
def converter_output(delay_line, head, command_nm, model):
    """The torque applied this sample if this sample's command is ``command_nm``
    (the oldest command in the line; this one itself without delay)."""
    if model.delay_samples == 0:
        return saturate(command_nm, model)
    return saturate(delay_line[head], model)


@njit
def converter_step(delay_line, head, command_nm, model):
    """Take this sample's command, return (applied torque, next head).

    ``delay_line`` is updated in place: it holds the last ``delay_samples``
    commands, the oldest at ``head``.
    """
    applied = converter_output(delay_line, head, command_nm, model)
    if model.delay_samples == 0:
        return applied, head
    delay_line[head] = command_nm
    return applied, (head + 1) % model.delay_samples
