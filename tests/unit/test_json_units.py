"""Every command's --json carries ``schema_version`` and ``units`` (issue 29, item 3 and its Done-when)."""
import json

import pytest
from typer.testing import CliRunner

from softprop import cli
from softprop.core.summary import json_units

runner = CliRunner()


def _json(args):
    r = runner.invoke(cli.app, args)
    assert r.exit_code == 0, r.output
    return json.loads(r.stdout)


@pytest.mark.parametrize("args,system", [(["theory", "minimal", "--json"], "softprop-simulation"),
                                         (["lattice", "--no-measure", "--json"], "softprop-lattice")])
def test_every_number_of_a_simulation_unit_command_has_its_unit(args, system):
    obj = _json(args)
    assert obj["schema_version"] == cli.JSON_SCHEMA_VERSIONS[args[0]] and obj["units"]["system"] == system
    keys = obj["units"]["keys"]
    for k, v in obj.items():
        if isinstance(v, (int, float)) and not isinstance(v, bool) and k != "schema_version":
            assert keys.get(k) is not None, f"{args[0]} --json: {k} has no unit"
    assert set(obj["units"]["symbols"]) >= ({"L", "T"} if system == "softprop-simulation" else {"dx", "dt"})


def test_theory_units_follow_the_quantities():
    keys = _json(["theory", "minimal", "--json"])["units"]["keys"]
    assert keys["d0"] == "L" and keys["t_R"] == "T" and keys["C1"] == "1"
    assert keys["vp_quasistatic"] == "L T-1" and keys["dx_over_d0_quasistatic"] == "1" and keys["params"] is None


def test_si_commands_read_the_unit_from_the_key_name():
    obj = {"inputs": {"height_m": 2e-5, "u1_m_per_s": 4.8e-3, "viscosity_Pa_s": 1e-3, "A": 4.0,
                      "cells": [{"name": "a", "d0_m": 8e-6, "kS_N_per_m": 7e-6, "kB_J": None}]},
           "pairs": [{"rate_m_per_s": 1e-7, "time_to_separate_s": 30.0}], "wall_s": 1.0}
    u = json_units("sort", obj)
    assert u["system"] == "SI"
    k = u["keys"]
    assert k["inputs"]["height_m"] == "m" and k["inputs"]["u1_m_per_s"] == "m s-1"
    assert k["inputs"]["viscosity_Pa_s"] == "Pa s" and k["inputs"]["A"] is None
    assert k["inputs"]["cells"] == [{"name": None, "d0_m": "m", "kS_N_per_m": "N m-1", "kB_J": "J"}]
    assert k["pairs"] == [{"rate_m_per_s": "m s-1", "time_to_separate_s": "s"}] and k["wall_s"] == "s"
