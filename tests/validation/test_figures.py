"""Figure experiments run (tiny grids) and reproduce the paper's qualitative claims."""
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.apps.experiments import fig2, fig3, fig4


def test_fig3_signs_and_growth(tmp_path):
    r = fig3.run({"quick": True, "C1": {"minimal": [0.25, 0.75], "ring": [0.25, 0.75], "capsule": [0.75, 1.0]}})
    mm, ring, cap = (r["series"][m] for m in ("minimal", "ring", "capsule"))
    assert 0 < mm[0]["dx_over_d0"] < mm[1]["dx_over_d0"]
    assert 0 > ring[0]["dx_over_d0"] > ring[1]["dx_over_d0"]
    assert 0 > cap[0]["dx_over_d0"] > cap[1]["dx_over_d0"]
    # simulation against theory at each simulated point: the quasi-static solution of the same equations bounds
    # the MM's step from above (the finite T1/t_R = 19 leaves a transient that lowers it, docs/deviations.md
    # item 10: the simulation is 1/1.4 of it), and its printed curve samples the same closed form
    from softprop.theory.minimal import MMParams, all_forms

    for p in mm:
        qs = all_forms(MMParams(u1=p["u1"], A=p["A"]))["dx_over_d0_quasistatic"]
        assert 0.5 * qs < p["dx_over_d0"] < qs, (p["C1"], p["dx_over_d0"], qs)
    th = r["theory_minimal"]
    assert len(th) == 50 and all(b["quasistatic"] > a["quasistatic"] for a, b in zip(th, th[1:]))
    paths = fig3.plot(r, tmp_path)
    assert all(p.exists() and p.stat().st_size > 1000 for p in paths)


def test_fig4_A1_gives_zero_and_grows_with_A(tmp_path):
    r = fig4.run({"quick": True, "A": [1.0, 3.0]})
    for model in ("minimal", "ring", "capsule"):
        s = r["series"][model]
        # zero up to the start-up transient and the fast-forward budget (1e-4 d0 per section)
        assert abs(s[0]["dx_over_d0"]) < 5e-4
        assert abs(s[1]["dx_over_d0"]) > 20 * abs(s[0]["dx_over_d0"])
    fig4.plot(r, tmp_path)


def test_fig2_capsule_widens_and_lags_more_with_C(tmp_path):
    r = fig2.run({"quick": True, "C": [0.49, 0.98]})
    a, b = r["runs"]["0.49"], r["runs"]["0.98"]
    # the paper's mesh in --quick too, and both shapes stationary within the run
    assert a["nodes"] == b["nodes"] == 642 and a["stationary"] and b["stationary"]
    assert b["plateau_dy_over_d0"] > a["plateau_dy_over_d0"] > 1.0
    assert b["v_over_u"] < a["v_over_u"] < 1
    # the shape relaxes over many t_R (the paper: ~t_R), but well inside the run
    assert 3.0 < b["settling_tR"] < 0.75 * b["t_over_tR"][-1]
    names = {c["claim"]: c["agrees"] for c in fig2.checks(r)}
    assert names["Delta y' > Delta y'' > d0 (capsule widens with C, bullet shape)"]
    fig2.plot(r, tmp_path)


def test_fig2_settling_time_of_an_exponential_approach():
    tau, tol = 4.0, 0.01
    t = np.linspace(0.0, 60.0, 60001)
    y = 1.0 - np.exp(-t / tau)
    # |y - y_end| = exp(-t/tau) - exp(-T/tau) <= tol
    expect = -tau * np.log(tol + np.exp(-t[-1] / tau))
    assert abs(fig2.settling_time(t, y, tol) - expect) < 2e-3
    assert fig2.settling_time(t, np.ones_like(t), tol) == 0.0


def test_figure_cli(tmp_path):
    res = CliRunner().invoke(app, ["figure", "nofig", "--out", str(tmp_path)])
    assert res.exit_code == 2 and "NAME" in res.output


@pytest.mark.slow
@pytest.mark.parametrize("name", ["fig2", "fig3", "fig4"])
def test_figure_cli_quick_full_grid(tmp_path, name):
    res = CliRunner().invoke(app, ["figure", name, "--out", str(tmp_path)])
    assert res.exit_code == 0, res.output
    assert json.loads((tmp_path / f"{name}.json").read_text())["figure"] == name
