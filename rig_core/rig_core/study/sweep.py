"""``rigctl sweep``: a scenario over every combination of a parameter grid, on all cores."""

import itertools
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
import multiprocessing

import numpy as np
import yaml

from rig_core.params import ParameterError
from rig_core.study.simulate import evaluate, is_controlled, uncontrolled_amplitude

# Metrics reported per combination.
ROW_METRICS = ("amplitude_rad_s", "mean_bit_velocity_rad_s", "stuck_fraction",
               "stick_slip_period_s", "vrf_percent", "peak_motor_torque_nm",
               "final_bit_velocity_rad_s", "final_motor_torque_nm")
# Work is sent to the workers in chunks of about this many runs.
CHUNK_RUNS = 20


def parse_grid(text):
    """"section.key=v1,v2,..." or "section.key=start:stop:count" -> (key, values)."""
    key, sep, values = text.partition("=")
    if not sep or not key.strip() or not values.strip():
        raise ParameterError(f"--grid {text!r}: expected section.key=v1,v2,... or "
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
            raise ParameterError(f"--grid {text!r}: start:stop:count needs two numbers and a "
                                 "whole count >= 1") from None
    return key, [yaml.safe_load(v) for v in values.split(",")]


def combinations(grids):
    """Every combination of the grids, as [{key: value}] (first grid slowest)."""
    keys = [k for k, _ in grids]
    return [dict(zip(keys, values)) for values in itertools.product(*(v for _, v in grids))]


def _run_chunk(scenario, params, chunk):
    rows = []
    for overrides in chunk:
        _, m = evaluate(scenario, params.replace(overrides))
        rows.append({**overrides, **{k: m[k] for k in ROW_METRICS},
                     "implausible": "; ".join(m.get("implausible", [])) or None})
    return rows


def sweep(scenario, params, grids, jobs=None, progress=None):
    """Rows of metrics, one per combination, in grid order; and the wall time."""
    combos = combinations(grids)
    for overrides in combos:  # fail before any work on a bad value
        params.replace(overrides)
    if is_controlled(params):
        uncontrolled_amplitude(params)  # once here; forked workers inherit the cache
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(combos)))
    chunks = [combos[i:i + CHUNK_RUNS] for i in range(0, len(combos), CHUNK_RUNS)]
    bar = progress(total=len(combos)) if progress else None
    started = time.perf_counter()
    results = [None] * len(chunks)
    if jobs == 1:
        for i, chunk in enumerate(chunks):
            results[i] = _run_chunk(scenario, params, chunk)
            if bar:
                bar.update(len(chunk))
    else:
        # fork: workers inherit the compiled kernels instead of loading them again
        context = multiprocessing.get_context("fork")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
            futures = {pool.submit(_run_chunk, scenario, params, chunk): i
                       for i, chunk in enumerate(chunks)}
            for future in as_completed(futures):
                results[futures[future]] = future.result()
                if bar:
                    bar.update(len(chunks[futures[future]]))
    if bar:
        bar.close()
    return [row for chunk in results for row in chunk], time.perf_counter() - started
