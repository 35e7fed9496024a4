"""The DAQ bridge's hardware configuration: one YAML file (config/daq.yaml), loaded
into typed dataclasses and validated at start. An error names the key, the bad
value and its unit. ROS-free, so that the backends and tests use it without ROS.
"""

import math
from dataclasses import dataclass
from pathlib import Path

import yaml

from rig_core.params import ParameterError, yaml_problem
from rig_core.sensors import EDGES_PER_PULSE, counts_per_revolution

BACKENDS = ("model", "nidaqmx")
TERMINALS = ("DEFAULT", "RSE", "NRSE", "DIFF", "PSEUDO_DIFF")


def _item(unit, doc, kind=float, check=None, optional=False):
    """A config field: unit and doc for messages, its type, a check returning what is
    wrong (or None), and whether it may be left out (its default then applies)."""
    return dict(unit=unit, doc=doc, kind=kind, check=check, optional=optional)


def _positive(value):
    return None if value > 0 else "must be > 0"


def _non_negative(value):
    return None if value >= 0 else "must be >= 0"


def _one_of(*choices):
    return lambda value: None if value in choices else "must be one of " + ", ".join(choices)


@dataclass(frozen=True)
class EncoderConfig:
    counter: str                 # NI counter, e.g. Dev1/ctr0
    pulses_per_rev: int = 500    # encoder lines (pulses) per revolution
    decoding: str = "X4"         # quadrature decoding: X1, X2 or X4

    SPEC = {"counter": _item("-", "NI-DAQmx counter (physical channel)", str),
            "pulses_per_rev": _item("pulses/rev", "encoder pulses per revolution", int,
                                    _positive, optional=True),
            "decoding": _item("-", "quadrature decoding", str, _one_of(*EDGES_PER_PULSE),
                              optional=True)}

    @property
    def counts_per_rev(self):
        return counts_per_revolution(self.pulses_per_rev, self.decoding)


@dataclass(frozen=True)
class AnalogInputConfig:
    channel: str                 # NI analog input, e.g. Dev1/ai0; "" = not wired
    units_per_volt: float = 1.0  # linear scale: value = units_per_volt * V + offset
    offset: float = 0.0
    terminal: str = "DEFAULT"    # input terminal configuration
    min_v: float = -10.0         # input range, V
    max_v: float = 10.0

    SPEC = {"channel": _item("-", "NI-DAQmx analog input (\"\" = not wired)", str),
            "units_per_volt": _item("unit/V", "scale: value = units_per_volt * V + offset"),
            "offset": _item("unit", "scale offset", optional=True),
            "terminal": _item("-", "terminal configuration", str, _one_of(*TERMINALS),
                              optional=True),
            "min_v": _item("V", "lower end of the input range", optional=True),
            "max_v": _item("V", "upper end of the input range", optional=True)}


@dataclass(frozen=True)
class CommandOutputConfig:
    channel: str                 # NI analog output to the converter's torque input
    full_scale_torque_nm: float  # N m at 100 % of the converter's torque input
    volts_at_0_percent: float = 0.0
    volts_at_100_percent: float = 10.0

    SPEC = {"channel": _item("-", "NI-DAQmx analog output", str),
            "full_scale_torque_nm": _item("N m", "torque at 100 % of the converter's input",
                                          check=_positive),
            "volts_at_0_percent": _item("V", "output voltage for 0 %", optional=True),
            "volts_at_100_percent": _item("V", "output voltage for 100 %", optional=True)}

    def percent(self, torque_nm):
        """Converter input, percent of full capacity."""
        return 100.0 * torque_nm / self.full_scale_torque_nm

    def volts(self, torque_nm):
        """Analog output voltage for a torque (N m -> percent -> volts)."""
        return self.volts_at_0_percent + self.percent(torque_nm) / 100.0 * (
            self.volts_at_100_percent - self.volts_at_0_percent)


@dataclass(frozen=True)
class SafetyConfig:
    min_torque_nm: float         # commands are clamped to [min, max], with a warning
    max_torque_nm: float
    safe_torque_nm: float = 0.0  # written at start, by the watchdog and at shutdown
    watchdog_samples: int = 10   # samples without a command before the safe torque

    SPEC = {"min_torque_nm": _item("N m", "lowest torque command written"),
            "max_torque_nm": _item("N m", "highest torque command written"),
            "safe_torque_nm": _item("N m", "torque written when commands stop", optional=True),
            "watchdog_samples": _item("samples", "samples without a command before the "
                                      "safe torque", int, _positive, optional=True)}


@dataclass(frozen=True)
class DaqConfig:
    backend: str
    encoders: dict               # {"top_drive": EncoderConfig, "bit": EncoderConfig}
    load_cell: dict              # {"weight_on_bit": ..., "torque_on_bit": AnalogInputConfig}
    torque_estimate: AnalogInputConfig  # the converter's torque estimate; channel "" = none
    command: CommandOutputConfig
    safety: SafetyConfig
    sample_clock_source: str = ""  # "" = the AI task's own clock; or a terminal
    read_timeout_s: float = 1.0    # longest wait for a hardware sample, s
    source: str = ""               # the file it came from, for messages

    @property
    def device(self):
        """The NI device of the analog inputs ("Dev1" of "Dev1/ai0")."""
        return self.load_cell["weight_on_bit"].channel.split("/")[0]


def _value(key, raw, spec):
    unit = "" if spec["unit"] == "-" else f" {spec['unit']}"
    kind = spec["kind"]
    if kind is str:
        if not isinstance(raw, str):
            raise ParameterError(f"{key} = {raw!r}: must be a string ({spec['doc']})")
        value = raw
    elif kind is int:
        if isinstance(raw, bool) or not isinstance(raw, int):
            raise ParameterError(f"{key} = {raw!r}{unit}: must be a whole number ({spec['doc']})")
        value = raw
    else:
        if isinstance(raw, str):
            try:
                raw = float(raw)
            except ValueError:
                pass
        if isinstance(raw, bool) or not isinstance(raw, (int, float)):
            raise ParameterError(f"{key} = {raw!r}{unit}: not a number ({spec['doc']})")
        value = float(raw)
        if not math.isfinite(value):
            raise ParameterError(f"{key} = {raw!r}{unit}: must be finite")
    problem = spec["check"] and spec["check"](value)
    if problem:
        raise ParameterError(f"{key} = {raw!r}{unit}: {problem}")
    return value


def _section(cls, tree, key):
    """Build dataclass ``cls`` from the mapping at ``key``: unknown or missing keys and
    bad values raise ParameterError naming them."""
    if not isinstance(tree, dict):
        raise ParameterError(f"{key}: missing or not a mapping")
    unknown = sorted(set(tree) - set(cls.SPEC))
    if unknown:
        raise ParameterError(f"{key}.{unknown[0]}: unknown key (known: {', '.join(cls.SPEC)})")
    values = {}
    for name, spec in cls.SPEC.items():
        if name not in tree:
            if spec["optional"]:
                continue
            raise ParameterError(f"{key}.{name}: missing ({spec['unit']}, {spec['doc']})")
        values[name] = _value(f"{key}.{name}", tree[name], spec)
    return cls(**values)


TOP_LEVEL = ("backend", "sample_clock_source", "read_timeout_s", "encoders", "load_cell",
             "torque_estimate", "command", "safety")


def from_tree(tree, source="daq config"):
    """DaqConfig from a parsed YAML tree."""
    if not isinstance(tree, dict):
        raise ParameterError(f"{source}: not a mapping of settings")
    unknown = sorted(set(tree) - set(TOP_LEVEL))
    if unknown:
        raise ParameterError(f"{unknown[0]}: unknown key in {source} (known: {', '.join(TOP_LEVEL)})")
    backend = tree.get("backend")
    if backend not in BACKENDS:
        raise ParameterError(f"backend = {backend!r}: must be one of {', '.join(BACKENDS)}")
    clock = tree.get("sample_clock_source", "")
    if not isinstance(clock, str):
        raise ParameterError(f"sample_clock_source = {clock!r}: must be a string")
    timeout_s = _value("read_timeout_s", tree.get("read_timeout_s", 1.0),
                       _item("s", "longest wait for a hardware sample", check=_positive))
    encoders = tree.get("encoders")
    load_cell = tree.get("load_cell")
    for key, value, names in (("encoders", encoders, ("top_drive", "bit")),
                              ("load_cell", load_cell, ("weight_on_bit", "torque_on_bit"))):
        if not isinstance(value, dict):
            raise ParameterError(f"{key}: missing or not a mapping")
        extra = sorted(set(value) - set(names))
        if extra:
            raise ParameterError(f"{key}.{extra[0]}: unknown key (known: {', '.join(names)})")
    config = DaqConfig(
        backend=backend,
        encoders={name: _section(EncoderConfig, encoders.get(name), f"encoders.{name}")
                  for name in ("top_drive", "bit")},
        load_cell={name: _section(AnalogInputConfig, load_cell.get(name), f"load_cell.{name}")
                   for name in ("weight_on_bit", "torque_on_bit")},
        torque_estimate=_section(AnalogInputConfig, tree.get("torque_estimate", {"channel": ""}),
                                 "torque_estimate"),
        command=_section(CommandOutputConfig, tree.get("command"), "command"),
        safety=_section(SafetyConfig, tree.get("safety"), "safety"),
        sample_clock_source=clock, read_timeout_s=timeout_s, source=str(source))
    _check_consistency(config)
    return config


def _check_consistency(config):
    s, c = config.safety, config.command
    if s.min_torque_nm > s.max_torque_nm:
        raise ParameterError(f"safety.min_torque_nm = {s.min_torque_nm} N m: above "
                             f"safety.max_torque_nm = {s.max_torque_nm} N m")
    if not s.min_torque_nm <= s.safe_torque_nm <= s.max_torque_nm:
        raise ParameterError(f"safety.safe_torque_nm = {s.safe_torque_nm} N m: outside "
                             f"[{s.min_torque_nm}, {s.max_torque_nm}] N m")
    for key in ("min_torque_nm", "max_torque_nm"):
        percent = c.percent(getattr(s, key))
        if not -100.0 <= percent <= 100.0:
            raise ParameterError(f"safety.{key} = {getattr(s, key)} N m: {percent:.1f} % of "
                                 f"command.full_scale_torque_nm = {c.full_scale_torque_nm} N m, "
                                 "outside the converter's -100..100 %")
    for key, channel in [("load_cell.weight_on_bit", config.load_cell["weight_on_bit"]),
                         ("load_cell.torque_on_bit", config.load_cell["torque_on_bit"]),
                         ("torque_estimate", config.torque_estimate)]:
        if channel.min_v >= channel.max_v:
            raise ParameterError(f"{key}.min_v = {channel.min_v} V: not below max_v = "
                                 f"{channel.max_v} V")
    if config.backend == "nidaqmx":
        for key, channel in [("load_cell.weight_on_bit", config.load_cell["weight_on_bit"].channel),
                             ("load_cell.torque_on_bit", config.load_cell["torque_on_bit"].channel),
                             ("command.channel", c.channel),
                             ("encoders.top_drive.counter", config.encoders["top_drive"].counter),
                             ("encoders.bit.counter", config.encoders["bit"].counter)]:
            if not channel:
                raise ParameterError(f"{key} = '': the nidaqmx backend needs this channel")


def default_path():
    """The package's config/daq.yaml: installed share/, else the source tree."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory("daq_bridge_node")) / "config" / "daq.yaml"
        if path.exists():
            return path
    except (ImportError, LookupError):
        pass
    return Path(__file__).resolve().parent.parent / "config" / "daq.yaml"


def load(path=None):
    """DaqConfig from a YAML file (default: the package's config/daq.yaml)."""
    path = Path(path) if path else default_path()
    try:
        text = path.read_text()
    except OSError as exc:
        raise ParameterError(f"daq config {path}: cannot read it ({exc.strerror})") from None
    try:
        tree = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ParameterError(f"daq config {path}: not valid YAML ({yaml_problem(exc)})") from None
    return from_tree(tree, source=path)
