"""One validation engine (rig_core.params.fields) for every configuration file: the
rig's parameters, the nodes' settings and the DAQ bridge's hardware file. Its
messages name the key, the value and the unit, and say what is wrong."""

import dataclasses
import math

import pytest

from daq_bridge_node import config as daq_config
from rig_core.params import SECTIONS, ParameterError, fields


def meta(kind=fields.NUMBER, check=None, nullable=False, unit="N m", doc="a torque"):
    return fields.setting(unit, doc, check, kind, nullable).metadata


@pytest.mark.parametrize("raw, field, message", [
    ("lots", meta(), "k = 'lots' N m: not a number (a torque)"),
    (True, meta(), "k = True N m: not a number (a torque)"),
    (math.inf, meta(), "k = inf N m: must be finite"),
    (-1.0, meta(check=fields.positive), "k = -1.0 N m: must be > 0"),
    (2.5, meta(fields.WHOLE, unit="samples", doc="a count"),
     "k = 2.5 samples: must be a whole number (a count)"),
    (5, meta(fields.TEXT, unit=fields.NO_UNIT, doc="a channel"),
     "k = 5: must be a string (a channel)"),
    (5, meta(fields.TEXT, fields.one_of("a", "b"), unit=fields.NO_UNIT),
     "k = 5: must be one of a, b"),
    ([[1, 2], [3]], meta(fields.INTERVALS, unit="s"), "k = [[1, 2], [3]] s: must be a list of"),
    (None, meta(), "k = None N m: not a number"),
])
def test_a_bad_value_is_named_with_its_unit_and_what_is_wrong(raw, field, message):
    with pytest.raises(ParameterError) as caught:
        fields.convert("k", raw, field)
    assert str(caught.value).startswith(message)


@pytest.mark.parametrize("raw, field, value", [
    ("1e-5", meta(), 1e-5),                       # YAML 1.1 reads 1e-5 as a string
    (3, meta(fields.WHOLE), 3),
    (None, meta(nullable=True), None),            # null: e.g. no limit
    ([1, 2, 3, math.inf], meta(fields.INTERVALS), ((1.0, 2.0), (3.0, math.inf))),  # ROS: flat
    ([[1, None]], meta(fields.INTERVALS), ((1.0, math.inf),)),
])
def test_a_good_value_comes_out_as_its_kind(raw, field, value):
    assert fields.convert("k", raw, field) == value


def test_a_section_names_unknown_and_missing_keys():
    with pytest.raises(ParameterError, match=r"safety\.max_torque: unknown key \(known: "
                                             r"min_torque_nm, max_torque_nm"):
        fields.build(daq_config.SafetyConfig, {"min_torque_nm": 0, "max_torque": 1}, "safety")
    with pytest.raises(ParameterError, match=r"safety\.max_torque_nm: missing \(N m, highest"):
        fields.build(daq_config.SafetyConfig, {"min_torque_nm": 0}, "safety")
    built = fields.build(daq_config.SafetyConfig, {"min_torque_nm": 0, "max_torque_nm": 1},
                         "safety")
    assert built.watchdog_samples == 10  # left out: its default


DAQ_SECTIONS = (daq_config.EncoderConfig, daq_config.AnalogInputConfig,
                daq_config.CommandOutputConfig, daq_config.SafetyConfig)


@pytest.mark.parametrize("section", [*SECTIONS.values(), *DAQ_SECTIONS],
                         ids=lambda c: c.__name__)
def test_every_configuration_field_is_one_of_the_engines(section):
    for f in dataclasses.fields(section):
        assert {"unit", "doc", "kind", "check", "nullable"} <= set(f.metadata), f.name
        assert f.metadata["kind"] in (fields.NUMBER, fields.WHOLE, fields.TEXT, fields.INTERVALS)
        assert f.metadata["unit"] and f.metadata["doc"], f.name
