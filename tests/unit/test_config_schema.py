"""Configs are pydantic models: strict types, ranges, no unknown keys; help and TOML templates from the schema."""
from __future__ import annotations

import pytest
from typer.testing import CliRunner

from softprop.api import MODELS, resolve
from softprop.cli import app
from softprop.config import (CapsuleConfig, FlowConfig, RbcLbmConfig, RbcStokesConfig, RunConfig, describe, load_toml,
                             template_toml, unit_text)
from softprop.errors import ParameterError


@pytest.mark.parametrize("cls, kw, match", [
    (RbcStokesConfig, {"subdivisions": 2.5}, "subdivisions: must be a whole number in \\[0, 4\\], got 2.5"),
    (RbcLbmConfig, {"periods": 1.5}, "periods: must be a whole number in \\[1, inf\\), got 1.5"),
    (CapsuleConfig, {"subdivisions": True}, "subdivisions: must be a whole number"),
    (CapsuleConfig, {"kS": float("nan")}, "kS: must be a finite number"),
    (CapsuleConfig, {"kS": -1.0}, "kS: must be in \\(0, inf\\), got -1.0"),
    (CapsuleConfig, {"kS": "0.2"}, "kS: must be a finite number"),
    (FlowConfig, {"waveform": "sawtooth"}, "waveform: must be one of rectangular, smoothed, two_harmonic"),
    (FlowConfig, {"k": 70.0}, "k: unknown parameter of FlowConfig"),
    (CapsuleConfig, {"a": 2.0}, "a: must be below the mean edge length"),
    # an int no float can hold: refused before the cross-field rules (A * T1) could overflow (found by CI's fuzz)
    (RbcLbmConfig, {"T1": 10**400}, "T1: must be in \\[1, 9007199254740992\\]"),
])
def test_direct_construction_is_strict(cls, kw, match):
    with pytest.raises(ParameterError, match=match):
        cls(**kw)


def test_configs_are_frozen_and_compare_by_value():
    a, b = RunConfig.from_flat("minimal", {"u1": 40}), RunConfig.from_flat("minimal", {"u1": 40.0})
    assert a == b and a.flow.u1 == 40.0 and isinstance(a.flow.u1, float)
    with pytest.raises(Exception):
        a.flow.u1 = 3.0  # the models are frozen


@pytest.mark.parametrize("model", MODELS)
def test_config_template_loads_back_to_the_defaults(model, tmp_path):
    text = CliRunner().invoke(app, ["config", model]).output
    assert text == template_toml(model)
    p = tmp_path / "c.toml"
    p.write_text(text)
    assert resolve(model, load_toml(p, model)) == resolve(model, {})
    # every key of the schema is in the file with its unit and range
    for row in describe(model):
        assert f"{row['key']} =" in text and row["range"] in text


@pytest.mark.parametrize("model", MODELS)
def test_run_model_help_lists_its_keys(model):
    r = CliRunner().invoke(app, ["run", model, "--help"])
    assert r.exit_code == 0
    for row in describe(model):
        assert row["key"] in r.output and f"[{unit_text(row['unit'])}]" in r.output
    if model != "rbc":  # a dimension is shown as its unit at the default scale, and the scale is named
        assert "[mm/s]" in r.output and "units.length" in r.output


def test_help_units_are_units():
    assert [unit_text(u) for u in ("length", "time", "viscosity", "length/time", "energy/area", "energy", "1", "dx")] \
        == ["um", "ms", "mPa s", "mm/s", "uN/m", "aJ", "1", "dx"]


def test_help_defaults_are_the_models_defaults():
    rows = {r["key"]: r for r in describe("ring")}
    assert rows["u1"]["default"] == 30.0 and rows["w"]["default"] == 6.0  # MODEL_DEFAULTS, not the field defaults
    assert rows["N"]["range"] == "in [3, 10000]"


def test_config_unknown_model_is_one_line():
    r = CliRunner().invoke(app, ["config", "blob"])
    assert r.exit_code == 2 and r.output.strip().startswith("softprop: error: MODEL")
