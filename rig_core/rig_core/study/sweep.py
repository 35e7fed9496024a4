"""``rigctl sweep``: a scenario over every combination of a parameter grid, as chunks
of runs on Dask (rig_core.study.engine); ``rigctl map`` is a sweep of two keys."""

import itertools
import math

import numpy as np
import yaml

from rig_core.params import ParameterError
from rig_core.study.simulate import evaluate
from rig_core.study.store import BOOL, FLOAT, TEXT

# Metrics reported per combination.
ROW_METRICS = ("amplitude_rad_s", "mean_bit_velocity_rad_s", "stuck_fraction",
               "stick_slip_period_s", "vrf_percent", "peak_motor_torque_nm",
               "final_bit_velocity_rad_s", "final_motor_torque_nm")


def parse_grid(text, option="--grid"):
    """"section.key=v1,v2,..." or "section.key=start:stop:count" -> (key, values)."""
    key, sep, values = text.partition("=")
    if not sep or not key.strip() or not values.strip():
        raise ParameterError(f"{option} {text!r}: expected section.key=v1,v2,... or "
                             "section.key=start:stop:count")
    key = key.strip()
    if values.count(":") == 2 and "," not in values:
        try:
            start, stop, count = values.split(":")
            count = int(count)
            if count < 1:
                raise ValueError
            return key, [float(v) for v in np.linspace(float(start), float(stop), count)]
        except ValueError:
            raise ParameterError(f"{option} {text!r}: start:stop:count needs two numbers and a "
                                 "whole count >= 1") from None
    return key, [yaml.safe_load(v) for v in values.split(",")]


def combinations(grids):
    """Every combination of the grids, as [{key: value}] (first grid slowest)."""
    keys = [k for k, _ in grids]
    return [dict(zip(keys, values)) for values in itertools.product(*(v for _, v in grids))]


def stick_slip(row):
    """Whether a run's bit still sticks in the metric window (the paper's "no stick"
    claims are stuck_fraction == 0: rig_core.study.reproduce)."""
    return row["stuck_fraction"] is not None and row["stuck_fraction"] > 0


def metric_row(m):
    """A run's metrics as a row's columns (and why it cannot stand, if so)."""
    return {**{k: m[k] for k in ROW_METRICS},
            "implausible": "; ".join(m.get("implausible", [])) or None}


class GridJob:
    """Run r of a sweep: the r-th combination of the grids (itertools.product's order,
    the first grid slowest), decoded from r alone."""

    def __init__(self, scenario, params, grids):
        self.scenario, self.params = scenario, params
        self.grids = [(key, list(values)) for key, values in grids]
        self.runs = math.prod(len(values) for _, values in self.grids)
        self.warm_params = params

    def overrides(self, r):
        out = {}
        for key, values in reversed(self.grids):
            r, i = divmod(r, len(values))
            out[key] = values[i]
        return dict(reversed(list(out.items())))

    def run(self, r):
        overrides = self.overrides(r)
        try:
            params = self.params.replace(overrides)
        except ParameterError as exc:  # (a combination bad only as a whole)
            where = ", ".join(f"{k}={v}" for k, v in overrides.items())
            raise ParameterError(f"run {r} ({where}): {exc}") from None
        _, m = evaluate(self.scenario, params)
        return {**overrides, **metric_row(m)}

    def definition(self):
        return {"scenario": self.scenario.name, "params": self.params.flat(),
                "grids": [[key, values] for key, values in self.grids]}

    def columns(self):
        return ([(key, value_kind(values)) for key, values in self.grids]
                + [(k, FLOAT) for k in ROW_METRICS]
                + [("stick_slip", BOOL), ("implausible", TEXT)])


def value_kind(values):
    """A table column's kind for a grid's values: numbers, else text (a law's name)."""
    numbers = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in values)
    return FLOAT if numbers else TEXT


def check_grids(params, grids):
    """Every value of every grid on its own (cheap, before any work): a bad one raises
    ParameterError naming it. (A combination that is bad only as a whole is refused by
    the run that meets it.)"""
    for key, values in grids:
        for value in values:
            params.replace({key: value})


def sweep(scenario, params, grids, jobs=None, progress=None, scheduler=None, out=None,
          chunk_runs=None, say=None):
    """Rows of metrics, one per combination, in grid order; and the wall time (cluster
    start included). ``jobs``: the embedded cluster's workers (default every core);
    ``scheduler``: a running Dask cluster instead; ``out``: a study folder (resumable)."""
    rows, stats = sweep_study(scenario, params, grids, jobs, progress, scheduler, out,
                              chunk_runs, say)
    return rows, stats["wall_s"]


def sweep_study(scenario, params, grids, workers=None, progress=None, scheduler=None, out=None,
                chunk_runs=None, say=None, command="sweep"):
    """(rows, the engine's stats) of a sweep; see sweep."""
    from rig_core.study.engine import run_study
    check_grids(params, grids)
    job = GridJob(scenario, params, grids)
    rows, stats = run_study(job, command, out, chunk_runs, scheduler, workers, progress, say)
    if out is not None:
        from rig_core.study.store import write_table
        stats["table"] = str(write_table([{**row, "stick_slip": stick_slip(row)} for row in rows],
                                         job.columns(), f"{out}/runs"))
    return rows, stats
