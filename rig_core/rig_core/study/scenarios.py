"""The paper's scenarios: parameter defaults, metric windows and what the paper says."""

from dataclasses import dataclass, field
from functools import lru_cache

import yaml

from rig_core import params as rig_params

# VRF = A_c / A_un: the uncontrolled amplitude comes from this scenario.
UNCONTROLLED_SCENARIO = "fig3"


@dataclass(frozen=True)
class Scenario:
    name: str
    title: str
    window_s: tuple            # (start, end) of the metric window, s
    settings: dict = field(hash=False)   # {"section.key": value} over rig.yaml
    paper: dict = field(hash=False)      # the paper's claim / numbers
    reference: dict = field(hash=False)  # the model spec's reference results


@lru_cache(maxsize=1)
def all_scenarios():
    """{name: Scenario} in the order of config/scenarios.yaml."""
    tree = yaml.safe_load((rig_params.config_dir() / "scenarios.yaml").read_text())
    return {name: Scenario(name=name, title=entry["title"],
                           window_s=tuple(float(t) for t in entry["window_s"]),
                           settings=dict(entry.get("set") or {}),
                           paper=dict(entry.get("paper") or {}),
                           reference=dict(entry.get("reference") or {}))
            for name, entry in tree.items()}


def get(name):
    scenarios = all_scenarios()
    if name not in scenarios:
        raise rig_params.ParameterError(
            f"scenario {name!r} is unknown; known: {', '.join(scenarios)}")
    return scenarios[name]


def resolve(name, files=(), sets=(), duration_s=None):
    """(Scenario, RigParams): rig.yaml <- scenario <- files <- --set <- --duration."""
    scenario = get(name)
    extra = list(sets)
    if duration_s is not None:
        extra.append(f"run.duration_s={duration_s}")
    return scenario, rig_params.load(scenario.settings, files, extra)


def uncontrolled_params(params):
    """The same rig with the uncontrolled scenario's own settings (controller off)."""
    return params.replace(get(UNCONTROLLED_SCENARIO).settings)
