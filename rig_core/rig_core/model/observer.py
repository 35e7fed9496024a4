"""Bit-speed observer from surface signals only: the top encoder's angle and the
motor torque (issue 7; beyond the paper, which measures w_b downhole).

The controller's two-disk model (its estimates J_t^, c_t^, c_d^, k_d^, J_b^) with the
torque on bit T_b as an unknown input that drifts as a random walk, so that no
friction law is assumed and stick (T_b = the shaft's reaction) and slip alike are
tracked. State z = (th_t, w_t, x2, w_b, T_b):

    d th_t / dt = w_t
    J_t dw_t/dt = -(c_d + c_t) w_t + c_d w_b - k_d x2 + T_t
    d x2 / dt   = w_t - w_b
    J_b dw_b/dt = c_d w_t - c_d w_b + k_d x2 - T_b
    d T_b / dt  = 0 (+ noise)

The motor torque is held over each sample (the converter is digital), so the
zero-order-hold discretisation is exact: z_k^- = A z_{k-1} + B T_{k-1}. The
measurement is th_t; the correction z_k = z_k^- + L (th_t,k - th_t,k^-) uses the
steady-state Kalman gain L for the noise levels of config ``observer.*``.
"""

import functools
from typing import NamedTuple

import numpy as np

from rig_core._jit import njit

STATE = ("theta_t", "omega_t", "twist", "omega_b", "torque_on_bit")
N_STATE = len(STATE)
# Riccati iteration: stop when the gain changes by less than this (relative).
GAIN_TOLERANCE = 1e-12
MAX_RICCATI_ITERATIONS = 1_000_000
TAYLOR_TERMS = 24


class ObserverModel(NamedTuple):
    """Discrete observer: z^- = A z + B T, z = z^- + L (th_t - z^-[0])."""

    A: np.ndarray  # (5, 5)
    B: np.ndarray  # (5,)
    L: np.ndarray  # (5,)


def continuous_model(model):
    """(A, B) of dz/dt = A z + B T_t for a PlantModel (the controller's estimates)."""
    J_t, J_b, c_t, c_d, k_d = model.J_t, model.J_b, model.c_t, model.c_d, model.k_d
    A = np.array([
        [0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, -(c_d + c_t) / J_t, -k_d / J_t, c_d / J_t, 0.0],
        [0.0, 1.0, 0.0, -1.0, 0.0],
        [0.0, c_d / J_b, k_d / J_b, -c_d / J_b, -1.0 / J_b],
        [0.0, 0.0, 0.0, 0.0, 0.0]])
    B = np.array([0.0, 1.0 / J_t, 0.0, 0.0, 0.0])
    return A, B


def expm(M):
    """Matrix exponential by scaling and squaring of a Taylor series (M is small here:
    h times the rig's rates)."""
    squarings = max(0, int(np.ceil(np.log2(max(np.linalg.norm(M, 1), 1e-300) / 0.5))))
    S = M / 2.0 ** squarings
    result, term = np.eye(len(M)), np.eye(len(M))
    for n in range(1, TAYLOR_TERMS):
        term = term @ S / n
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def discretise(A, B, sample_period_s):
    """Zero-order hold: (A_d, B_d) from exp([[A, B], [0, 0]] h)."""
    n = len(A)
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n] = A, B
    E = expm(M * sample_period_s)
    return np.ascontiguousarray(E[:n, :n]), np.ascontiguousarray(E[:n, n])


def kalman_gain(A, Q, C, R):
    """Steady-state gain of the filter z = z^- + L (y - C z^-), by iterating the
    Riccati recursion to its fixed point."""
    P = Q.copy()
    L = np.zeros(len(A))
    for _ in range(MAX_RICCATI_ITERATIONS):
        P_prior = A @ P @ A.T + Q
        L_new = P_prior @ C / (C @ P_prior @ C + R)
        P = P_prior - np.outer(L_new, C @ P_prior)
        if not np.all(np.isfinite(L_new)):  # overflowed: no point iterating on
            raise ArithmeticError("observer: the Riccati iteration overflowed")
        if np.max(np.abs(L_new - L)) <= GAIN_TOLERANCE * np.max(np.abs(L_new)):
            return L_new
        L = L_new
    raise ArithmeticError("observer: the Riccati iteration did not converge")


@functools.lru_cache(maxsize=256)
def design(model, sample_period_s, angle_noise_rad, top_torque_noise_nm, bit_torque_step_nm):
    """The observer for a PlantModel and the noise levels it is tuned for (cached: the
    Riccati iteration takes longer than a run; the arrays returned are shared, and no
    kernel writes to them)."""
    A, B = discretise(*continuous_model(model), sample_period_s)
    # torque noise on the top disk moves w_t by B[1] T per sample; T_b walks
    Q = np.diag([0.0, (top_torque_noise_nm * B[1]) ** 2, 0.0, 0.0, bit_torque_step_nm ** 2])
    C = np.array([1.0, 0.0, 0.0, 0.0, 0.0])
    return ObserverModel(A=A, B=B, L=kalman_gain(A, Q, C, angle_noise_rad ** 2))


def new_estimate():
    """The rig at rest, nothing on the bit: the paper's initial condition."""
    return np.zeros(N_STATE)


@njit
def observer_predict(z, previous_motor_torque_nm, model):
    """Time update of ``z`` in place: the model over the last period, with the torque
    applied in it."""
    n = z.shape[0]
    prior = np.empty(n)  # (loops, not A @ z: a BLAS call costs more than this 5 x 5)
    for i in range(n):
        total = model.B[i] * previous_motor_torque_nm
        for j in range(n):
            total += model.A[i, j] * z[j]
        prior[i] = total
    for i in range(n):
        z[i] = prior[i]


@njit
def observer_correct(z, theta_t_measured, model):
    """Measurement update of ``z`` in place with this sample's top angle."""
    innovation = theta_t_measured - z[0]
    for i in range(z.shape[0]):
        z[i] += model.L[i] * innovation


@njit
def observer_step(z, first, theta_t_measured, previous_motor_torque_nm, model):
    """Advance the estimate ``z`` in place to this sample: the time update (not at the
    first sample), then the correction."""
    if not first:
        observer_predict(z, previous_motor_torque_nm, model)
    observer_correct(z, theta_t_measured, model)
