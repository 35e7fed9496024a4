"""Torque on bit: the stick-slip friction law of the paper, Eq. (3)/(5).

    lambda_s = mu_s R,  lambda_k = mu_k R,  lambda_d = d_c R,  lambda_str = mu_str R^2
    T_st     = c_d (x1 - x3) + k_d x2          torque the shaft puts on a stuck bit
    T_cf     = (2/3) lambda_s W_b              break-away torque
    T_dr(w)  = (2/3) lambda_k W_b
             + 2 W_b (lambda_s - lambda_k) f(lambda_d w)
             + (1/2) W_b lambda_str w,
    f(x)     = (2 - exp(-x) (x^2 + 2x + 2)) / x^3.

f(x) -> 1/3 as x -> 0, so T_dr(0+) = T_cf; but the closed form cancels
catastrophically there (2 - 2 + O(x^3)), so small arguments use its series
    f(x) = sum_n (-1)^n x^n / (n! (n + 3)).
"""

import math
from typing import NamedTuple

from rig_core._jit import njit

# Below this argument f(x) is evaluated by its series. At x = 0.5 the closed form
# loses about 6 eps / x^3 ~ 5e-15 (relative) to cancellation, and the series'
# truncation error after SERIES_TERMS terms is below x^N / N! ~ 1e-22.
SERIES_SWITCH_X = 0.5
SERIES_TERMS = 18


class BitModel(NamedTuple):
    """Torque-on-bit coefficients in the form the equations use."""

    W_b: float         # weight on bit, N
    lambda_s: float    # mu_s R, m
    lambda_k: float    # mu_k R, m
    lambda_d: float    # d_c R, s/rad
    lambda_str: float  # mu_str R^2, s m/rad


def bit_model(W_b, R, mu_s, mu_k, d_c, mu_str):
    """Derived coefficients of Eq. (3) from the physical bit parameters."""
    return BitModel(W_b=W_b, lambda_s=mu_s * R, lambda_k=mu_k * R,
                    lambda_d=d_c * R, lambda_str=mu_str * R * R)


@njit
def stribeck_shape_series(x):
    """f(x) by its alternating series, accurate for small x (terms fall as x^n / n!)."""
    total = 0.0
    term = 1.0  # (-1)^n x^n / n!
    for n in range(SERIES_TERMS):
        total += term / (n + 3)
        term *= -x / (n + 1)
    return total


@njit
def stribeck_shape_closed(x):
    """f(x) by its closed form, accurate away from zero."""
    return (2.0 - math.exp(-x) * (x * x + 2.0 * x + 2.0)) / (x * x * x)


@njit
def stribeck_shape(x):
    """f(x) = (2 - e^-x (x^2 + 2x + 2)) / x^3 for x >= 0, f(0) = 1/3."""
    if x < SERIES_SWITCH_X:
        return stribeck_shape_series(x)
    return stribeck_shape_closed(x)


@njit
def break_away_torque(bit):
    """T_cf = (2/3) lambda_s W_b, N m."""
    return 2.0 / 3.0 * bit.lambda_s * bit.W_b


@njit
def drag_torque(speed, bit):
    """T_dr(w) for a slipping bit, w = |x3| >= 0 in rad/s; T_dr(0+) = T_cf."""
    return (2.0 / 3.0 * bit.lambda_k * bit.W_b
            + 2.0 * bit.W_b * (bit.lambda_s - bit.lambda_k) * stribeck_shape(bit.lambda_d * speed)
            + 0.5 * bit.W_b * bit.lambda_str * speed)
