"""The controller's on/off schedule (``controller.on_intervals_s``) on the sample grid,
as the offline loop and smc_controller_node both apply it."""

import math

import numpy as np


def switch_samples(on_intervals_s, sample_period_s):
    """[(k_on, k_off)]: the controller is on for samples k_on <= k < k_off.

    A switch takes effect at the first sample at or after its instant.
    """
    def first_sample_at_or_after(t):
        return math.inf if t == math.inf else int(math.ceil(t / sample_period_s - 1e-9))
    return [(first_sample_at_or_after(on), first_sample_at_or_after(off))
            for on, off in on_intervals_s]


def controller_on_at(sample, switches):
    """Is the controller on at sample index ``sample``?"""
    return any(k_on <= sample < k_off for k_on, k_off in switches)


def schedule_mask(on_intervals_s, sample_period_s, n_samples):
    """controller_on_at for every sample index, as an array."""
    mask = np.zeros(n_samples, dtype=np.bool_)
    for k_on, k_off in switch_samples(on_intervals_s, sample_period_s):
        mask[min(k_on, n_samples):min(k_off, n_samples)] = True
    return mask
