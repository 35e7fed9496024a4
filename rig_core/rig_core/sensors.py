"""What the rig's sensors make of the motion: quadrature encoder counts and the
velocity a DAQ derives from them, and linear (volts to units) scaling.

The DAQ bridge reads counts and volts through these, so that any sensor model of the
simulator can quantise through the same functions and both see the rig one way.
"""

import math

# Edges counted per pulse (line) of a quadrature encoder, by decoding type.
EDGES_PER_PULSE = {"X1": 1, "X2": 2, "X4": 4}


def counts_per_revolution(pulses_per_rev, decoding="X4"):
    """Counts of one revolution: pulses per revolution x edges counted per pulse."""
    return pulses_per_rev * EDGES_PER_PULSE[decoding]


def counts_to_angle_rad(counts, counts_per_rev):
    """Angle (rad) of an encoder count."""
    return counts * (2.0 * math.pi / counts_per_rev)


def difference_velocity(angle_rad, previous_angle_rad, sample_period_s):
    """Velocity (rad/s) as a DAQ derives it: the backward difference of two angle
    samples one period apart (quantised to 2 pi / (counts_per_rev h))."""
    return (angle_rad - previous_angle_rad) / sample_period_s


def linear(volts, units_per_volt, offset):
    """A linear sensor or actuator scale: units = units_per_volt * volts + offset."""
    return units_per_volt * volts + offset
