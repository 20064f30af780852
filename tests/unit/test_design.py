"""softprop design: inputs, the theory search against analytic optima, constraints, the paper's waveform.

The search is tested on synthetic g(C) curves, where the optimum is known in closed form: for
g = g0 + alpha C^2 and C = k u, a two-level waveform (u, -u/A for T, A T) separates two cells at
rate = alpha (k_a^2 - k_b^2) u^3 (A - 1) / A^2, largest at the amplitude cap and A = 2.
"""
import math
from dataclasses import replace

import numpy as np
import pytest

from softprop.apps.design import (Candidate, CellModel, DesignJob, cell_regimes, evaluate, paper_candidate, search,
                             sim_values, time_scale, wall_shear)
from softprop.errors import ParameterError
from softprop.apps.quasistatic import GCurve, default_samples

BASE = {"cells": ["healthy:d0=8um,kS=7uN/m", "sickle:d0=8um,kS=10uN/m"], "height": "21 um",
        "max_wall_shear": "1 Pa", "min_section_tR": 40, "max_frequency": "10 Hz", "sections": 3}


def synthetic_models(job, g):
    regs = cell_regimes(job)
    C_max = max(r.C1 for r in regs.values()) * 1.001
    Cs = default_samples(C_max, 41)
    curve = GCurve("synthetic", tuple(Cs), tuple(g(np.asarray(Cs))), tuple(0.0 for _ in Cs))
    return {n: CellModel(next(c for c in job.cells if c.name == n), r.t_R_s, r.C1 / job.u_max, r.chi, r, curve)
            for n, r in regs.items()}


def quadratic(C):
    return 0.95 + 0.01 * np.asarray(C) ** 2


def test_wall_shear_cap_sets_the_amplitude():
    job = DesignJob.from_inputs({"design": BASE})
    # tau_w = 2 eta u / w: 1 Pa in 2w = 21 um with water -> 5.25 mm/s
    assert job.u_max == pytest.approx(5.25e-3, rel=1e-12)
    assert wall_shear(4.8e-3, 21e-6, 1e-3) == pytest.approx(0.9142857, rel=1e-6)


def test_search_finds_the_analytic_two_level_optimum():
    job = DesignJob.from_inputs({"design": BASE})
    models = synthetic_models(job, quadratic)
    best = search(job, models)["best"]
    assert best.levels[0] == 1.0 and best.u_s == pytest.approx(job.u_max, rel=1e-4)
    # the rate is flat in A at its optimum ((A - 1)/A^2 has a zero slope at A = 2), so the interpolated curve's
    # small errors move A by a little and the rate by much less
    assert best.durations[1] == pytest.approx(2.0, rel=1e-2)
    ka, kb = (models[n].C_per_u for n in job.pair)
    expect = 0.01 * (ka**2 - kb**2) * job.u_max**3 * (2 - 1) / 2**2
    assert evaluate(job, models, best)["rate_m_per_s"] == pytest.approx(expect, rel=1e-5)


def test_more_levels_do_not_beat_two_levels_in_the_theory():
    """The rate is linear in the time fractions at fixed levels: a zero-mean optimum needs only two levels."""
    job = DesignJob.from_inputs({"design": {**BASE, "sections": 4}})

    def bumpy(C):  # non-monotone, like the RBC's g
        C = np.asarray(C)
        return 0.951 - 0.1 * C**2 + 0.9 * C**3

    models = synthetic_models(job, bumpy)
    res = search(job, models)
    r2 = res["per_K"][2]["theory"]["rate_m_per_s"]
    for K in (3, 4):
        rK = res["per_K"][K]["theory"]
        assert rK is not None, f"the {K}-level search found no feasible waveform"  # else nothing was compared
        # the K-level optimum reaches the two-level rate (measured: equal to 1e-11) and does not beat it
        assert r2 * (1 - 1e-4) <= rK["rate_m_per_s"] <= r2 * (1 + 1e-6)
        # ... because its backward levels collapse onto one: two distinct levels (measured: equal to 1e-5)
        levels = res["per_K"][K]["candidate"]["levels"]
        assert levels[0] == 1.0 and np.ptp(levels[1:]) < 1e-3 * abs(levels[1])
    assert len(res["best"].levels) == 2


def test_candidates_respect_the_constraints():
    job = DesignJob.from_inputs({"design": {**BASE, "max_frequency": "2 Hz"}})
    models = synthetic_models(job, quadratic)
    best = search(job, models)["best"]
    figs = evaluate(job, models, best)
    assert figs["wall_shear_Pa"] <= 1.0 * (1 + 1e-9)
    t_min = 40 * max(m.t_R_s for m in models.values())
    assert min(best.durations) * best.T_s >= t_min * (1 - 1e-12)
    assert best.period_s >= 1 / 2.0 * (1 - 1e-12)
    # the frequency cap binds here: T_s grows until the period is 0.5 s
    assert best.period_s == pytest.approx(0.5, rel=1e-9)
    assert time_scale(job, models, (1.0, 2.0)) == pytest.approx(0.5 / 3, rel=1e-12)


def test_channel_length_constraint_limits_the_stroke():
    job = DesignJob.from_inputs({"design": {**BASE, "channel_length": "100 um"}})
    models = synthetic_models(job, quadratic)
    best = search(job, models)["best"]
    assert best.stroke_m() <= 100e-6 * (1 + 1e-9)
    free = search(DesignJob.from_inputs({"design": BASE}), models)["best"]
    assert free.stroke_m() > 100e-6


def test_paper_waveform_moved_inside_the_constraints():
    job = DesignJob.from_inputs({"design": {**BASE, "max_wall_shear": "0.5 Pa", "min_section_tR": 100}})
    models = synthetic_models(job, quadratic)
    cand, notes = paper_candidate(job, models)
    assert cand.u_s == pytest.approx(job.u_max) and cand.durations == (1.0, 4.0)
    assert cand.T_s == pytest.approx(100 * models["healthy"].t_R_s)
    assert any("capped" in n for n in notes) and any("raised" in n for n in notes)


def test_sim_values_keep_each_cells_regime():
    job = DesignJob.from_inputs({"design": BASE})
    models = synthetic_models(job, quadratic)
    cand = Candidate(4e-3, 30e-3, (1.0, -0.5), (1.0, 2.0))
    from softprop.config import RunConfig
    from softprop.apps.quasistatic import scales

    for n, m in models.items():
        v = sim_values(job, models, cand, n)
        cfg = RunConfig.from_flat("rbc_stokes", v)
        sc = scales("rbc_stokes", v)
        C = 2 * abs(cfg.flow.u1) * sc["r0"] * sc["t_R"] / sc["w"] ** 2
        assert C == pytest.approx(m.C_per_u * 4e-3, rel=1e-9)
        assert cfg.flow.T1 / sc["t_R"] == pytest.approx(30e-3 / m.t_R_s, rel=1e-9)
        assert cfg.flow.waveform == "piecewise" and cfg.flow.levels == (1.0, -0.5)
        assert sc["d0"] / (2 * sc["w"]) == pytest.approx(m.chi, rel=1e-9)


@pytest.mark.parametrize("change,param", [
    ({"max_wall_shear": None}, "max_wall_shear"),
    ({"pair": ["healthy", "healthy"]}, "pair"),
    ({"pair": ["healthy", "other"]}, "pair"),
    ({"objective": "speed"}, "objective"),
    ({"max_wall_shear": "1 m"}, "max_wall_shear"),
    ({"min_section_tR": -1}, "min_section_tR"),
    ({"sections": 2.5}, "sections"),
    ({"colour": "red"}, "colour"),
    ({"height": "5 um"}, "height"),
    ({"method": "fem"}, "method"),
])
def test_bad_inputs_name_the_parameter(change, param):
    d = {**BASE, **change}
    d = {k: v for k, v in d.items() if v is not None}
    with pytest.raises(ParameterError, match=f"^{param}"):
        DesignJob.from_inputs({"design": d})


def test_job_key_changes_with_the_question_not_with_refine():
    a = DesignJob.from_inputs({"design": BASE})
    assert a.key() == replace(a, refine=7).key()
    assert a.key() != replace(a, seed=1).key()
    assert not math.isnan(a.u_max)


@pytest.mark.parametrize("method", ["lbm", "slit"])
def test_walled_verification_points_keep_each_cells_regime(method):
    """A walled method (each engine of the walled run): the run of each cell at its C (of u_s) and T1/t_R, on
    that engine, the shape on whole steps."""
    from softprop.config import resolve_rbc_lbm as resolve

    job = DesignJob.from_inputs({"design": {**BASE, "method": method}})
    models = synthetic_models(job, quadratic)
    cand = Candidate(4e-3, 10e-3, (1.0, -0.3, 0.5, -0.2), (1.0, 2.0, 1.0, 4.5))
    for n, m in models.items():
        cfg = resolve(sim_values(job, models, cand, n))
        assert cfg.engine == method
        C = 2 * abs(cfg.u1) * cfg.r0 * cfg.t_R / (0.5 * cfg.ny) ** 2
        assert C == pytest.approx(m.C_per_u * 4e-3, rel=1e-9)
        assert cfg.T1 / cfg.t_R == pytest.approx(10e-3 / m.t_R_s, rel=2 / cfg.T1)
        assert cfg.waveform == "piecewise" and cfg.make_waveform().mean() == pytest.approx(0, abs=1e-15)
        assert cfg.levels[:3] == (1.0, -0.3, 0.5) and cfg.levels[3] == pytest.approx(-0.2, rel=5 / cfg.T1)
        assert all(abs(s.t1 - round(s.t1)) < 1e-6 for s in cfg.make_waveform().sections())


def test_length_objective_minimises_the_channel_length():
    """objective = length: the channel needed to separate by `distance` (stroke + the faster cell's drift over the
    separation time) is no longer than for the rate optimum; objective = time is the rate optimum."""
    rate_job = DesignJob.from_inputs({"design": {**BASE, "sections": 2}})
    models = synthetic_models(rate_job, quadratic)
    by_rate = search(rate_job, models)["best"]
    len_job = DesignJob.from_inputs({"design": {**BASE, "sections": 2, "objective": "length", "distance": "20 um"}})
    by_len = search(len_job, models)["best"]
    L = evaluate(len_job, models, by_len)["channel_length_m"]
    assert L <= evaluate(len_job, models, by_rate)["channel_length_m"] * (1 + 1e-9)
    time_job = DesignJob.from_inputs({"design": {**BASE, "sections": 2, "objective": "time"}})
    assert search(time_job, models)["best"] == by_rate
