"""The half-period map of ``softprop orbit`` at A = 1 (``half_period = yes``, issue 40): G = R_x Q+, the forward
section and then the mirror x -> -x about a fixed plane, with P = G^2 the plain period (the backward section of the
symmetric waveform is the forward one mirrored). A relative fixed point of G, G(X) = X + s e_x, steps zero per
period: P(X) = G(X + s e_x) = G(X) - s e_x = X.

Physics: G squared is the period map (the engines are mirror-equivariant); G's orbit steps zero over a plain period
to round-off; G's multipliers square to P's. Machinery: refused where the waveform is not symmetric.
"""
from __future__ import annotations

import numpy as np
import pytest

from softprop.errors import ParameterError
from softprop.apps.orbit import build, find_orbit

MINIMAL = {"A": 1.0, "integrator": "rk4", "dt": 2e-4}
RING = {"A": 1.0, "integrator": "rk4", "dt": 1e-3}
#: the cheapest slit case (tests/unit/test_orbit_hookstep.py's SLIT_A1)
SLIT_A1 = {"engine": "slit", "preset": "half", "C1": 0.03, "r0": 2.25, "subdivisions": 1, "A": 1.0}


@pytest.mark.parametrize("model, keys", [("minimal", MINIMAL), ("ring", RING), ("rbc", SLIT_A1)])
def test_half_period_map_squared_is_the_period_map(model, keys):
    """G(G(X)) = P(X) from a state after one plain period (deformed, not the start shape): the mirror commutes
    with the flow's reversal (on the slit: with the kernel on the grid, about the start shape's plane)."""
    pm, gm = build(model, keys), build(model, keys, half_period=True)
    x = pm(pm.engine.initial_positions())
    y = pm(x)
    assert np.abs(gm(gm(x)) - y).max() < 1e-9 * pm.d0
    # G itself moves the cell by the mirrored stroke: far from zero, unlike P at A = 1
    assert abs(gm(x)[0].mean() - x[0].mean()) > 100 * abs(y[0].mean() - x[0].mean())


@pytest.mark.parametrize("model, keys", [("minimal", MINIMAL), ("ring", RING)])
def test_half_period_orbit_steps_zero_and_its_multipliers_square_to_the_periods(model, keys):
    # the multipliers on the minimal model only (its dense Jacobian: 9 + 2 maps; the ring's Arnoldi on its 2e5
    # multiplier is slow and outside the difference step's linear range)
    k = 4 if model == "minimal" else 0
    g = find_orbit(model, {**keys, "half_period": "yes", "start_periods": 1, "multipliers": k, "orbit_tol": 1e-11})
    p = find_orbit(model, {**keys, "start_periods": 1, "multipliers": k, "orbit_tol": 1e-11})
    assert g["converged"] and p["converged"] and g["half_period"] and not p["half_period"]
    # the period's step from G's orbit: zero to round-off (the floor of test_orbit.py's A = 1 test), while G's
    # own step is the mirrored stroke
    prm = g["params"]
    floor = (g["period"] / prm["dt"]) * np.finfo(float).eps * prm["u1"] * prm["T1"] / g["d0"]
    assert abs(g["dx_over_d0"]) <= 10 * g["residual_over_d0"] + floor
    assert abs(g["half_step_over_d0"]) > 1.0
    # the same symmetric state: the plain period from either orbit has the same v/u~ in both sections
    assert np.allclose(g["v_over_u"], p["v_over_u"], rtol=1e-8, atol=0)
    if model == "minimal":
        # G's translation along x is reversed by the mirror: the neutral multiplier -1
        assert [n["multiplier"] for n in g["neutral"]] == [-1.0, 1.0]
        assert all(n["deviation"] < 1e-6 for n in g["neutral"])
        # DP = DG^2 at the orbit: G's multipliers squared are P's (the dense Jacobian gives all of them)
        gm = sorted(q["abs"] ** 2 for q in g["multipliers"])
        pm = sorted(q["abs"] for q in p["multipliers"])
        assert np.allclose(gm, pm, rtol=1e-4, atol=1e-6), (gm, pm)


def test_half_period_needs_the_symmetric_waveform():
    with pytest.raises(ParameterError, match="half_period"):
        build("minimal", {"A": 0.5}, half_period=True)
    with pytest.raises(ParameterError, match="half_period"):
        find_orbit("minimal", {"A": 0.5, "half_period": "yes"})
