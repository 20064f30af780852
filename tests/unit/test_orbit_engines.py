"""``softprop orbit`` over the engine registry (issue 40: every quasi-steady model and engine), as Dedalus tests its
schemes: the period map of every quasi-steady walled engine is the plain run's period, and on the boundary-integral
engine the orbit of the RBC between walls is found directly (slow).

The slit engine's orbit at the same point is not asserted: its period map has a cluster of multipliers at
0.74-1.003 in the symmetric class (docs/orbit.md "The orbit on the boundary-integral engine"), where the
search stalls; that is a measured property of the immersed boundary, not a check.
"""
from __future__ import annotations

import numpy as np
import pytest

from softprop.api import run as run_api
from softprop.apps.orbit import find_orbit
from softprop.engines import get, walled_engines

#: every walled engine without fluid memory (the lattice carries its fluid: refused, tests/unit/test_orbit.py)
QUASI_STEADY = [name for name in walled_engines() if get(name).quasi_steady]

#: preset quick at T1 = 2 t_R: 162 nodes, a period map of 320-1600 right-hand sides
FAST = {"preset": "quick", "T1_over_tR": 2.0}


def test_the_registry_has_quasi_steady_walled_engines():
    assert len(QUASI_STEADY) >= 2 and all(not get(e).fluid_lattice for e in QUASI_STEADY)


@pytest.mark.parametrize("engine", QUASI_STEADY)
def test_period_map_is_the_plain_runs_period(engine):
    """From one start period, the search's first residual map is the plain run's second period: the same step
    to round-off, on every quasi-steady walled engine (a tolerance the start meets: no Newton step)."""
    keys = {**FAST, "engine": engine}
    plain = run_api("rbc", {**keys, "periods": 2}).summary
    o = find_orbit("rbc", {**keys, "start_periods": 1, "multipliers": 0, "orbit_tol": 1.0, "max_maps": 3})
    assert o["engine"] == engine and o["converged"] and o["newton_steps"] == 0 and o["period_maps"] == 1
    assert o["dx_over_d0"] == pytest.approx(plain["dx"][1] / plain["d0"], rel=1e-9, abs=1e-13)
    assert np.isfinite(o["residual_over_d0"]) and o["residual_over_d0"] > 0.0


@pytest.mark.slow
def test_bim_orbit_converges_in_a_few_maps():
    """The RBC between walls on the boundary-integral engine (preset quick): Newton-Krylov from one start period
    reaches 1e-9 d0 in two steps (one leading multiplier near 1, 0.998, the next below 0.45: observed 3.3e-12 d0
    after 10 maps), and the plain run's step after the start lies within its own distance from the orbit."""
    from softprop.engines.bim import BimEngine

    name = BimEngine.name
    assert name in QUASI_STEADY
    keys = {"preset": "quick", "engine": name}
    o = find_orbit("rbc", {**keys, "start_periods": 1, "multipliers": 0, "orbit_tol": 1e-9, "max_maps": 14})
    assert o["converged"] and o["residual_over_d0"] <= 1e-9 and o["newton_steps"] <= 3, o["residual_history"]
    plain = run_api("rbc", {**keys, "periods": 2}).summary
    start = o["residual_history"][0]  # |P(X1) - X1 - dx| of the plain run's second period
    assert abs(plain["dx"][1] / plain["d0"] - o["dx_over_d0"]) <= start
    assert o["dx_over_d0"] > 0.0  # the asymmetric waveform (A = 4) moves the cell forward


def test_translation_floor_table_is_generated_and_holds_its_claims():
    """docs/orbit.md's translation-floor blocks are benchmarks/orbit_equivariance.py's tables of its JSON, and the
    JSON holds what the page says: the immersed boundary's period map (slit, preset half, C1 = 0.03, 642 nodes)
    moves by >= 1e-4 d0 under a sub-grid shift along x, a hundred times the boundary integral's; along z half a
    spacing changes the slit's next step by > 20%, and the plain run from there stays > 20% below the unshifted
    step over its last five periods (the settled step depends on the cell's z position)."""
    import json
    import re
    from pathlib import Path

    from benchmarks.orbit_equivariance import JSON, settle_table, table

    data = json.loads(JSON.read_text())
    doc = (Path(__file__).resolve().parents[2] / "docs" / "orbit.md").read_text()
    for mark, body in (("orbit-equivariance", table(data)), ("orbit-equivariance-settle", settle_table(data))):
        m = re.search(rf"<!-- {mark} -->\n(.*?)\n<!-- /{mark} -->", doc, re.S)
        assert m is not None and m.group(1).strip() == body.strip(), mark
    rows = {r["engine"]: r for r in data["rows"]}
    slit, bim = rows["slit"], rows["bim"]

    def floor(r, axis):
        return {q["shift_dx"]: q for q in r["shifts"] if q["axis"] == axis}

    for s, q in floor(slit, "x").items():
        assert q["floor_over_d0"] >= 1e-4 and q["floor_over_d0"] > 100 * floor(bim, "x")[s]["floor_over_d0"], s
    z = floor(slit, "z")[0.5]
    assert z["step_change_over_d0"] < -0.2 * slit["step_over_d0"]
    late = slit["settle"]["steps_over_d0"][-5:]
    assert len(slit["settle"]["steps_over_d0"]) >= 8 and max(late) < 0.8 * slit["step_over_d0"], late
