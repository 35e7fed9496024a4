#!/usr/bin/env python3
"""Prototype for issue 7 (not part of the product yet): a delay-aware SMC that feeds
the paper's controller the state predicted tau ahead, offline, in plain Python over
the core's kernels (about 1.5 s per 60 s run).

At sample k the controller knows the measured state x_k and the d = tau / h commands
still in the converter's delay line (they are its own last d commands). It integrates
its own model (the controller's estimates: J_t^, c_t^, k_d^, c_d^ and the TOB
coefficients it assumes) over those d samples, floor included, and computes the SMC
command from the predicted x_{k+d} instead of x_k. "smith" adds the prediction error
seen now, x_k - x^_{k|k-d}, to the new prediction (a Smith-predictor correction, a
crude disturbance estimate), which is what makes it robust.

    python bench/predictive_prototype.py             # fig8a, fig8b: baseline, plain, smith
    python bench/predictive_prototype.py --bounds    # every Table 1 estimate at +-its bound
    python bench/predictive_prototype.py --tob 0.2   # the predictor's TOB coefficients +-20 %

Measured (2026-12-14): baseline VRF 58.0 / 52.9 % (at the worst Table 1 bounds 131 %
with stick, fig8a); plain predictor 0.07 / 0.00 %;
smith 0.04 / 0.00 %. Worst of the 16 sign combinations of the Table 1 bounds: plain
82.9 % with 36 % stuck (fig8a), 103.9 % (fig8b); smith 3.51 % / 1.23 %, no stick.
TOB coefficients +-20 % (16 combinations): plain 96.7 % with stick (fig8a); smith
0.14 % / 0.00 %. Ideal sensors; the bit's mode is taken as stuck when w_b = 0.
"""

import argparse
import dataclasses
import itertools

import numpy as np

from rig_core import scenarios
from rig_core.actuator import converter_step, new_delay_line, saturate
from rig_core.controller import initial_state, smc_step
from rig_core.plant import PlantModel, PlantState, plant_step, rest_state
from rig_core.simulate import controller_on_at, scenario_metrics, switch_samples
from rig_core.tob import bit_model

TABLE1_BOUNDS = {"J_t_hat": "eps_Jt", "c_t_hat": "eps_ct", "k_d_hat": "eps_kd",
                 "c_d_hat": "eps_cd"}
TOB_KEYS = ("mu_s", "mu_k", "d_c", "mu_str")


def run(name, sets=(), tob_factors=None, predict=True, smith=False):
    scenario, params = scenarios.resolve(name, [], list(sets), None)
    h, n, c = params.run.sample_period_s, params.n_samples, params.controller
    plant, bit, converter = params.plant_model(), params.bit_model(), params.converter_model()
    d, gains, substeps = converter.delay_samples, params.smc_gains(), params.substeps
    model = PlantModel(J_t=c.J_t_hat, J_b=params.plant.J_b, c_t=c.c_t_hat, c_d=c.c_d_hat,
                       k_d=c.k_d_hat)
    assumed = dataclasses.asdict(params.bit)
    for key, factor in (tob_factors or {}).items():
        assumed[key] *= factor
    bit_hat = bit_model(**assumed)
    switches = switch_samples(c.on_intervals_s, h)
    state, ctrl = rest_state(), initial_state()
    line, head = new_delay_line(converter, c.open_loop_torque_nm), 0
    predictions, omega_b, applied_nm = {}, np.empty(n), np.empty(n)
    for k in range(n):
        x = np.array([state.omega_t, state.theta_t - state.theta_b, state.omega_b])
        on = controller_on_at(k, switches)
        if on and predict and d > 0:
            mode = 0 if x[2] == 0 else (1 if x[2] > 0 else -1)
            p = PlantState(x[1], 0.0, x[0], x[2], mode)
            for j in range(d):
                p = plant_step(p, saturate(line[(head + j) % d], converter), h, substeps,
                               model, bit_hat)
            x_ahead = np.array([p.omega_t, p.theta_t - p.theta_b, p.omega_b])
            predictions[k + d] = x_ahead.copy()
            if smith and k in predictions:
                x_ahead += x - predictions.pop(k)
            ctrl, out = smc_step(ctrl, True, *x_ahead, h, gains)
        else:
            ctrl, out = smc_step(ctrl, on, *x, h, gains)
        applied, head = converter_step(line, head, out.torque_nm, converter)
        omega_b[k], applied_nm[k] = state.omega_b, applied
        if k + 1 < n:
            state = plant_step(state, applied, h, substeps, plant, bit)
    return scenario_metrics(scenario, params, np.arange(n) * h, omega_b, applied_nm, 0.0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", nargs="+", default=["fig8a", "fig8b"])
    parser.add_argument("--bounds", action="store_true",
                        help="worst case over every Table 1 estimate at +- its bound")
    parser.add_argument("--tob", type=float, metavar="F",
                        help="worst case over the predictor's TOB coefficients x (1 +- F)")
    args = parser.parse_args()
    for name in args.scenario:
        _, params = scenarios.resolve(name, [], [], None)
        c = dataclasses.asdict(params.controller)
        cases = [((), None)]
        if args.bounds:
            cases = [([f"controller.{k}={c[k] + s * c[e]}" for (k, e), s in
                       zip(TABLE1_BOUNDS.items(), signs)], None)
                     for signs in itertools.product((-1, 1), repeat=4)]
        elif args.tob:
            cases = [((), dict(zip(TOB_KEYS, factors))) for factors in
                     itertools.product((1 - args.tob, 1 + args.tob), repeat=4)]
        for label, options in [("baseline SMC", dict(predict=False)),
                               ("state predictor", dict()),
                               ("predictor + smith", dict(smith=True))]:
            results = [run(name, sets, tob, **options) for sets, tob in cases]
            worst = max(results, key=lambda m: (m["stuck_fraction"] > 0, m["vrf_percent"]))
            print(f"{name:8s} {label:18s} worst of {len(cases):2d}: VRF "
                  f"{worst['vrf_percent']:7.2f} %  stuck {100 * worst['stuck_fraction']:5.1f} %  "
                  f"peak torque {worst['peak_motor_torque_nm']:6.1f} N m", flush=True)


if __name__ == "__main__":
    main()
