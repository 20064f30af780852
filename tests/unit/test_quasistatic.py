"""Quasi-static waveform theory: g(C) from steady runs, the predicted step, and the limits it must obey.

The minimal model (free draining) has an exact quasi-static solution (softprop.theory.minimal): the steady runs
must reproduce its g(C) = 1 - (2/3) h(C)^2 / w^2, the predicted step its v_p T, and direct runs must approach the
prediction as the sections grow, with an error that falls as 1/T (a fixed transient per period).
"""
import math
from dataclasses import replace

import numpy as np
import pytest

from softprop.api import run
from softprop.errors import ParameterError
from softprop.flows.waveforms import RectangularPulse
from softprop.apps.quasistatic import (GCurve, default_samples, g_curve, quasistatic_step, relative_step, steady_row,
                                  theory_check)
from softprop.theory.minimal import MMParams, half_height, quasistatic
from tests.unit.test_flows import all_waveforms

MM = {"mobility": "none", "integrator": "dopri5", "rtol": 1e-9}
B, W = 2.0, 3.0


def g_exact(C):
    """v/u~ of the MM's steady shape (supplement's force balance, solved exactly)."""
    return 1.0 - 2.0 / 3.0 * half_height(C, B) ** 2 / W**2 if C > 0 else 1.0 - 2.0 / 3.0 * B**2 / W**2


def test_steady_runs_reproduce_the_exact_minimal_model_g():
    for C in (0.0, 0.1, 0.2792526803190927, 0.5585053606381855, 1.5):
        r = steady_row("minimal", MM, C, duration_tR=100.0)
        # the settle estimate bounds how far the run is from steady
        assert abs(r["g"] - g_exact(C)) <= r["settle"] + 1e-8, (C, r)


def test_prediction_is_the_exact_quasistatic_step_of_the_minimal_model():
    p = MMParams()
    wf = RectangularPulse(p.u1, p.A, p.T1)
    step = quasistatic_step(wf, p.C, lambda C: np.vectorize(g_exact)(C))
    assert step == pytest.approx(quasistatic(p)["dx"], rel=1e-12)
    # the relative form: q = sum l tau g(C1 |l|)
    q = relative_step((1.0, -1.0 / p.A), (1.0, p.A), p.C1, np.vectorize(g_exact))
    assert q * p.u1 * p.T1 == pytest.approx(step, rel=1e-12)


@pytest.mark.parametrize("wf", all_waveforms(), ids=lambda w: w.name)
def test_rigid_particle_does_not_progress_and_reversal_reverses(wf):
    """Over the whole waveform registry (tests/unit/test_flows.all_waveforms)."""
    p = MMParams()
    flat = quasistatic_step(wf, p.C, lambda C: np.full(np.shape(C), 0.83))
    assert abs(flat) < 1e-9 * wf.peak() * wf.period
    g = np.vectorize(g_exact)
    fwd = quasistatic_step(wf, p.C, g)
    mirrored = replace(wf, **({"U": -wf.U} if hasattr(wf, "U") else {"u1": -wf.u1}))
    assert quasistatic_step(mirrored, p.C, g) == pytest.approx(-fwd, rel=1e-12, abs=1e-14)


def test_symmetric_waveform_gives_no_step():
    p = MMParams()
    assert quasistatic_step(RectangularPulse(40.0, 1.0, 0.6), p.C, np.vectorize(g_exact)) == pytest.approx(0, abs=1e-13)


def test_direct_runs_approach_the_prediction_as_one_over_T():
    """The error of the theory is a fixed transient per period: rel. error * T1/t_R (the lag) is the same at
    every T1, and the error itself falls below 2% at T1 = 300 t_R."""
    res = theory_check("minimal", {**MM, "periods": 3}, (30.0, 100.0, 300.0))
    rows = res["rows"]
    lags = [r["lag_tR"] for r in rows]
    assert max(lags) / min(lags) - 1 < 0.01, lags
    assert abs(rows[-1]["rel_error"]) < 0.02
    assert abs(rows[0]["rel_error"]) > abs(rows[1]["rel_error"]) > abs(rows[2]["rel_error"])
    # the steady g of the check is the exact one
    for C, gval in res["g"].items():
        assert gval == pytest.approx(g_exact(float(C)), abs=1e-7)
    # and the prediction is the closed form's
    p = MMParams()
    assert res["q_predicted"] == pytest.approx(quasistatic(p)["dx"] / (p.u1 * p.T1), rel=1e-6)


def test_four_level_waveform_run_matches_theory_at_long_sections():
    """Any zero-mean waveform: a four-level run at sections >= 100 t_R agrees with the theory to the transient."""
    p = MMParams()
    T1 = 200 * p.t_R
    levels, durations = (1.0, -0.25, 0.5, -0.125), (1.0, 4.0, 1.0, 4.0)
    r = run("minimal", {**MM, "waveform": "piecewise", "levels": list(levels), "durations": list(durations),
                        "T1": T1, "periods": 2})
    pred = relative_step(levels, durations, p.C1, np.vectorize(g_exact)) * p.u1 * T1
    got = r.summary["dx"][-1]
    # four switches, each a transient of the size seen in the two-level runs (~5 t_R of lag): a few percent
    assert got == pytest.approx(pred, rel=0.05)
    assert got < pred  # the transients after each switch lose ground, as in the two-level runs
    assert len(r.summary["v_over_u"]) == 4


def test_gcurve_interpolation_error_estimate_bounds_a_smooth_curve():
    def g(C):
        return 0.95 - 0.01 * np.asarray(C) ** 2 + 0.004 * np.asarray(C) ** 3 / (1 + np.asarray(C))

    Cs = default_samples(1.0, 9)
    c = GCurve("synthetic", tuple(Cs), tuple(g(Cs)), tuple(0.0 for _ in Cs))
    x = np.linspace(0, 1, 301)
    assert np.all(np.abs(c(x) - g(x)) <= c.error(x) + 1e-15)
    assert np.allclose(c(Cs), g(Cs), rtol=0, atol=1e-15)
    with pytest.raises(ParameterError, match="^C"):
        c(1.5)
    with pytest.raises(ParameterError, match="^C"):
        GCurve("bad", (0.1, 0.2), (1.0, 1.0), (0.0, 0.0))


def test_g_curve_goes_through_the_cache(tmp_path):
    c1 = g_curve("minimal", MM, [0.2, 0.5], duration_tR=20.0, cache_dir=tmp_path, workers=1)
    c2 = g_curve("minimal", {**MM, "u1": 10.0, "T1": 5.0}, [0.5, 0.2], duration_tR=20.0, cache_dir=tmp_path,
                 workers=1)
    # the steady runs do not depend on the waveform: the second curve is read from the cache, identical
    assert c1 == c2 and c1.C == (0.0, 0.2, 0.5)
    assert len(list((tmp_path).glob("*.json"))) == 3


def test_bad_inputs_are_one_line_errors():
    with pytest.raises(ParameterError, match="^model"):
        steady_row("rbc", {}, 0.1)
    with pytest.raises(ParameterError, match="^C"):
        steady_row("minimal", MM, -0.1)
    with pytest.raises(ParameterError, match="^waveform"):
        theory_check("minimal", {**MM, "waveform": "two_harmonic"}, (10.0,))
    assert math.isfinite(default_samples(2.0)[-1])


def test_lag_model_limits_and_fit_recovers_tau():
    from softprop.apps.quasistatic import fit_lag, lagged_step

    u, T, g = [4.0, -1.0], [1.0, 4.0], [0.95, 0.93]
    qs = sum(a * b * c for a, b, c in zip(u, T, g))
    assert lagged_step(u, T, g, 0.0) == qs
    assert lagged_step(u, T, g, 1e-6) == pytest.approx(qs, rel=1e-5)
    # T >> tau: the relative correction is -tau (1 + 1/A) / T1 (A = 4 here)
    tau = 1e-3
    assert (lagged_step(u, T, g, tau) - qs) / qs == pytest.approx(-tau * (1 + 1 / 4), rel=1e-3)
    # a rigid particle (one ratio) does not progress with or without the lag
    assert lagged_step(u, T, [0.9, 0.9], 0.3) == pytest.approx(0.0, abs=1e-15)
    # the fit inverts the model
    target = lagged_step(u, T, g, 0.37)
    assert fit_lag(u, T, g, target, 50.0) == pytest.approx(0.37, rel=1e-9)
    assert math.isnan(fit_lag(u, T, g, -1.0, 50.0))
