"""The controller as the controller node and the offline loop run it, one sample at a
time: which law (``controller.law``), where its bit signals come from, and whether it
acts on the latest sample or on the state predicted one converter delay ahead.

Laws (LAWS, the registry): ``smc``, the paper's sliding-mode controller
(rig_core.model.sliding_mode); ``pi``, ``soft_torque`` and ``impedance``, the field's
standard top-drive controllers (rig_core.model.baselines). Each maps the state at the
sample (w_t, th_t - th_b, w_b) to the commanded torque, keeps its internals in
ControlMemory.law_state (all zero at switch-on, reset when switched off) and reports
three of them on /rig/controller_state (LAWS[name].internals). While off, every law
commands the open-loop torque, as the rig's converter had before a controller was
engaged.

Bit speed source (``controller.bit_speed_source``): ``encoder`` takes w_b and
th_t - th_b from the encoders; ``observer`` from rig_core.model.observer, fed with the top
encoder and the motor torque applied over the last period.

Predictive mode (``controller.mode: predictive``, any law; issue 7, beyond the paper).
At sample k the converter still holds the controller's last d = tau / h commands, so
the torque of [t_k, t_k + tau] is known to it. It integrates its own model (its
Table 1 estimates, the torque on bit it assumes, the converter's floor and ceiling)
from the measured x_k over those d commands, and computes the law's command from the
predicted x^_{k+d|k}: the command then acts on the state it was computed for. A
model that is off drifts over tau, so the prediction error seen now is added back (a
Smith-predictor correction, which acts as a disturbance estimate):

    x*_{k+d} = x^_{k+d|k} + (x_k - x^_{k|k-d})

Predictions are made while the law is on; for the first d samples after a switch-on
there is none of now yet and x*_{k+d} = x^_{k+d|k} (a correction from the
open-loop stick-slip before would kick the new integrals).

The bit's mode at the start of a prediction: stuck when the bit did not move (its
speed reads exactly 0, as a difference of equal counts does), else slipping.
"""

from typing import NamedTuple

import numpy as np

from rig_core._jit import njit
from rig_core.model.baselines import (ImpedanceGains, PiGains, impedance_gains, pi_command,
                                      pi_gains, reference_speed, soft_torque_gains)
from rig_core.model.bit_friction import BitModel
from rig_core.model.converter import ConverterModel, saturate
from rig_core.model.observer import (ObserverModel, design, new_estimate, observer_predict,
                                     observer_step)
from rig_core.model.plant import (SLIP_BACKWARD, SLIP_FORWARD, STUCK, PlantModel, PlantState,
                                  plant_step)
from rig_core.model.sliding_mode import SmcGains, SmcState, smc_step

# The kernels' law codes.
SMC, PI, IMPEDANCE = 0, 1, 2
# The law's internals kept between samples (ControlMemory.law_state): the SMC's seven
# integrals (SmcState); a PI's integral; the impedance law's integral, the string
# torque's mean and whether that mean has started.
LAW_STATE_SIZE = 7


class Law(NamedTuple):
    """An entry of the registry: its kernel, its /rig/controller_state internals
    ((name, meaning with unit) x 3) and where it comes from."""

    kernel: int
    internals: tuple
    source: str
    label: str  # in messages and tables


LAWS = {
    "smc": Law(SMC, (("surface", "s, sliding surface, rad/s"),
                     ("equivalent_torque", "T_eq, N m"), ("switching_torque", "T_sw, N m")),
               "the paper, Eq. (6)-(11) (rig_core.model.sliding_mode)", "SMC"),
    "pi": Law(PI, (("speed_error", "omega_d - w_t, rad/s"),
                   ("proportional_torque", "K_p e, N m"), ("integral_torque", "K_i Int(e), N m")),
              "a stiff top-drive speed PI (rig_core.model.baselines)", "PI"),
    "soft_torque": Law(PI, (("speed_error", "omega_d - w_t, rad/s"),
                            ("proportional_torque", "K_p e, N m"),
                            ("integral_torque", "K_i Int(e), N m")),
                       "Kyllingstad & Nessjoen 2009 (rig_core.model.baselines)",
                       "soft-torque PI"),
    "impedance": Law(IMPEDANCE, (("reference_speed", "omega_ref, rad/s"),
                                 ("string_torque", "T_s = k_d^ x2, N m"),
                                 ("mean_string_torque", "mean(T_s), N m")),
                     "torque feedback after Z-Torque, Dwars 2015 (rig_core.model.baselines)",
                     "impedance law"),
}
GAIN_RULES = {"smc": pi_gains, "pi": pi_gains, "soft_torque": soft_torque_gains,
              "impedance": pi_gains}  # (the SMC's PiGains go unused)

# The operator's knobs: what a running controller takes (a ROS parameter set on
# smc_controller_node; rigctl simulate --change offline), from its next sample on: the
# set-point, the SMC's surface and switching gains, every law's gains. Every other
# parameter is fixed for the run (the plant, the converter, the estimates the
# predictor and observer are designed with, the schedule, the sample period).
LIVE_KEYS = ("controller.omega_d", "controller.lambda", "controller.kappa", "controller.delta1",
             "controller.delta2", "pi.bandwidth_factor", "pi.delay_phase_rad",
             "pi.damping_ratio", "pi.k_p", "pi.k_i", "pi.feedforward_nm",
             "soft_torque.impedance_factor", "soft_torque.k_p", "soft_torque.k_i",
             "impedance.impedance_factor", "impedance.mean_time_constant_s")


def live_changes(values):
    """``values`` ({key: value}) if every key is a live one (LIVE_KEYS), else
    ParameterError naming the first that is not."""
    from rig_core.params import ParameterError
    for key in values:
        if key not in LIVE_KEYS:
            raise ParameterError(f"{key}: fixed for the run (the live ones: "
                                 + ", ".join(LIVE_KEYS) + ")")
    return dict(values)


class LawOutput(NamedTuple):
    """One sample's command and the law's three internals (LAWS[law].internals)."""

    torque_nm: float
    internal_1: float
    internal_2: float
    internal_3: float
    on: bool


class ControlConfig(NamedTuple):
    """Everything the controller kernel needs, in kernel form."""

    law: int                    # SMC, PI or IMPEDANCE
    gains: SmcGains
    pi: PiGains                 # pi and soft_torque; the impedance law's speed loop
    impedance: ImpedanceGains
    open_loop_torque_nm: float  # every law's output while off, N m
    predictive: bool
    use_observer: bool
    delay_samples: int          # d = tau / h, the commands in the converter's line
    converter: ConverterModel   # its floor and ceiling, as the controller knows them
    model: PlantModel           # the controller's estimates
    bit: BitModel               # the torque on bit the predictor assumes
    substeps: int
    sample_period_s: float
    observer: ObserverModel


class ControlMemory(NamedTuple):
    """The controller's arrays, updated in place."""

    law_state: np.ndarray     # (LAW_STATE_SIZE,) the law's internals, zero at switch-on
    commands: np.ndarray      # (d,) its last d commands, the oldest at head
    predictions: np.ndarray   # (d, 3) x^_{j+d|j} for the last d samples j, at j mod d
    estimate: np.ndarray      # (5,) the observer's z
    counters: np.ndarray      # int64 [head, samples seen, predictions since switch-on]


def control_config(params):
    """ControlConfig of a RigParams."""
    c, o = params.controller, params.observer
    model, converter = params.predictor_plant_model(), params.converter_model()
    return ControlConfig(
        law=LAWS[c.law].kernel, gains=params.smc_gains(), pi=GAIN_RULES[c.law](params),
        impedance=impedance_gains(params), open_loop_torque_nm=c.open_loop_torque_nm,
        predictive=c.mode == "predictive",
        use_observer=c.bit_speed_source == "observer",
        delay_samples=converter.delay_samples, converter=converter,
        model=model, bit=params.predictor_bit_model(),
        substeps=params.substeps, sample_period_s=params.run.sample_period_s,
        observer=design(model, params.run.sample_period_s, o.angle_noise_rad,
                        o.top_torque_noise_nm, o.bit_torque_step_nm))


def new_memory(config):
    """At the start of the run: the law at rest, the converter's line full of the
    open-loop torque (as the converter's own), no predictions yet, the observer at rest."""
    d = max(config.delay_samples, 1)
    return ControlMemory(law_state=np.zeros(LAW_STATE_SIZE),
                         commands=np.full(d, config.open_loop_torque_nm),
                         predictions=np.zeros((d, 3)), estimate=new_estimate(),
                         counters=np.zeros(3, dtype=np.int64))


def reset_law(memory):
    """The law's internals back to their switch-on values (fresh integrals)."""
    memory.law_state[:] = 0.0


def open_loop_output(config):
    """What every law sends while off."""
    return LawOutput(config.open_loop_torque_nm, 0.0, 0.0, 0.0, False)


@njit
def law_step(on, x1, x2, x3, config, s):
    """The law's command from the state (w_t, th_t - th_b, w_b) it acts on; its
    internals ``s`` (ControlMemory.law_state) advance in place."""
    if not on:
        for i in range(s.shape[0]):
            s[i] = 0.0
        return LawOutput(config.open_loop_torque_nm, 0.0, 0.0, 0.0, False)
    h = config.sample_period_s
    if config.law == SMC:
        state, out = smc_step(SmcState(s[0], s[1], s[2], s[3], s[4], s[5], s[6]), True,
                              x1, x2, x3, h, config.gains)
        s[0], s[1], s[2] = state.int_speed_error, state.int_twist_rate, state.int_g1
        s[3], s[4], s[5], s[6] = state.int_g2, state.int_g3, state.int_g4, state.int_g5
        return LawOutput(out.torque_nm, out.surface, out.equivalent_nm, out.switching_nm, True)
    g = config.pi
    if config.law == PI:
        error = g.omega_d - x1
        integral = s[0]
        advanced, torque = pi_command(integral, error, h, g)
        s[0] = advanced
        return LawOutput(torque, error, g.k_p * error, g.k_i * integral, True)
    # IMPEDANCE
    z = config.impedance
    string = z.k_d_hat * x2
    if s[2] == 0.0:  # switched on at this sample: the mean starts at the torque now
        s[1] = string
        s[2] = 1.0
    else:
        s[1] += h / z.mean_time_constant_s * (string - s[1])
    reference = reference_speed(string, s[1], g.omega_d, z)
    advanced, torque = pi_command(s[0], reference - x1, h, g)
    s[0] = advanced
    return LawOutput(torque, reference, string, s[1], True)


@njit
def predict(omega_t, twist, omega_b, commands, head, config):
    """x^_{k+d|k}: the model integrated from x_k over the d commands in the line."""
    d = config.delay_samples
    mode = STUCK if omega_b == 0.0 else (SLIP_FORWARD if omega_b > 0.0 else SLIP_BACKWARD)
    state = PlantState(twist, 0.0, omega_t, omega_b, mode)
    for j in range(d):
        state = plant_step(state, saturate(commands[(head + j) % d], config.converter),
                           config.sample_period_s, config.substeps, config.model, config.bit)
    return state.omega_t, state.theta_t - state.theta_b, state.omega_b


@njit
def control_step(on, theta_t, theta_b, omega_t, omega_b, previous_motor_torque_nm, config,
                 memory):
    """One sample: (LawOutput, twist used, w_b used).

    The encoder values are as measured; ``previous_motor_torque_nm`` is the torque
    applied over the last sample period (used by the observer only)."""
    head, seen, predicted = memory.counters[0], memory.counters[1], memory.counters[2]
    observer_step(memory.estimate, seen == 0, theta_t, previous_motor_torque_nm,
                  config.observer)
    if config.use_observer:
        twist, bit_speed = memory.estimate[2], memory.estimate[3]
    else:
        twist, bit_speed = theta_t - theta_b, omega_b
    x1, x2, x3 = omega_t, twist, bit_speed
    d = config.delay_samples
    if config.predictive and d > 0 and on:
        a1, a2, a3 = predict(omega_t, twist, bit_speed, memory.commands, head, config)
        if predicted >= d:  # the prediction of now, made d samples ago
            x1 += a1 - memory.predictions[head, 0]
            x2 += a2 - memory.predictions[head, 1]
            x3 += a3 - memory.predictions[head, 2]
        else:
            x1, x2, x3 = a1, a2, a3
        memory.predictions[head, 0] = a1
        memory.predictions[head, 1] = a2
        memory.predictions[head, 2] = a3
        memory.counters[2] = predicted + 1
    else:
        memory.counters[2] = 0
    output = law_step(on, x1, x2, x3, config, memory.law_state)
    if d > 0:
        memory.commands[head] = output.torque_nm
        memory.counters[0] = (head + 1) % d
    memory.counters[1] = seen + 1
    return output, twist, bit_speed


def record_command(memory, config, torque_nm):
    """A command the controller sent without control_step (the stale-input fallback):
    it enters the converter's line all the same. The predictions restart, as their
    times no longer line up."""
    d = config.delay_samples
    if d > 0:
        head = memory.counters[0]
        memory.commands[head] = torque_nm
        memory.counters[0] = (head + 1) % d
    memory.counters[2] = 0


def skip_sample(memory, config, previous_motor_torque_nm, command_nm):
    """A sample the controller could not use (rejected as bad input), answered with
    ``command_nm``: the observer advances on its model alone, and the command enters
    the line (record_command)."""
    if memory.counters[1] > 0:
        observer_predict(memory.estimate, previous_motor_torque_nm, config.observer)
    record_command(memory, config, command_nm)
    memory.counters[1] += 1
