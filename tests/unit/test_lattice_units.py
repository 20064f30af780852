"""Lattice units from the dimensionless groups (softprop.config.lattice, `softprop lattice`, groups in `run rbc`)."""
from __future__ import annotations

import json

import pytest
from typer.testing import CliRunner

from softprop.cli import app
from softprop.config import resolve_rbc_lbm
from softprop.errors import ParameterError
from softprop.config.lattice import GROUPS, groups_of, lattice_values


@pytest.mark.parametrize("preset", ["paper", "quick", "chi05"])
def test_groups_and_lattice_values_invert_each_other(preset):
    cfg = resolve_rbc_lbm({"preset": preset})
    back = lattice_values(groups_of(cfg), cfg.A, cfg.r0, cfg.tau)
    for k in ("Sx", "ny", "Sz", "T1"):
        assert back[k] == getattr(cfg, k), k
    for k in ("u1", "kS", "kalpha", "kB", "kV"):
        assert back[k] == pytest.approx(getattr(cfg, k), rel=1e-12), k


def test_paper_groups_are_the_papers():
    g = groups_of(resolve_rbc_lbm({"preset": "paper"}))
    assert g["C1"] == pytest.approx(0.12, rel=1e-5) and g["chi"] == pytest.approx(18 / 47)
    assert g["T1_over_tR"] == pytest.approx(2e5 / 2301.04, rel=1e-5)
    assert g["Re"] == pytest.approx(1.6e-3 * 47 / (1 / 6))


@pytest.mark.parametrize("tau, factor", [(2.0, 3.0), (3.5, 6.0)])
def test_at_fixed_groups_the_steps_scale_as_one_over_nu(tau, factor):
    base = resolve_rbc_lbm({"preset": "paper", "C1": 0.12})
    fast = resolve_rbc_lbm({"preset": "paper", "C1": 0.12, "tau": tau})
    assert base.T1 / fast.T1 == pytest.approx(factor, rel=1e-4)
    gb, gf = groups_of(base), groups_of(fast)
    for k in GROUPS:
        assert gf[k] == pytest.approx(gb[k], rel=1e-4), k  # the same physics, up to whole steps
    assert abs(fast.u1) * 3**0.5 < 0.02  # Mach stays small


def test_a_group_and_the_value_it_sets_are_refused_together():
    with pytest.raises(ParameterError, match="C1: and kS are both given"):
        resolve_rbc_lbm({"preset": "quick", "C1": 0.1, "kS": 1e-3})
    with pytest.raises(ParameterError, match="chi"):
        resolve_rbc_lbm({"preset": "quick", "chi": -0.3})


def test_quick_point_at_the_papers_T1_over_tR():
    cfg = resolve_rbc_lbm({"preset": "quick", "subdivisions": 3, "T1_over_tR": 87})
    assert groups_of(cfg)["T1_over_tR"] == pytest.approx(87, rel=1e-4) and cfg.subdivisions == 3
    assert (cfg.Sx, cfg.ny, cfg.r0, cfg.kS) == (48, 24, 4.5, resolve_rbc_lbm({"preset": "quick"}).kS)


def test_lattice_command_reports_node_updates_and_a_measured_estimate():
    r = CliRunner().invoke(app, ["lattice", "--set", "preset=quick", "--set", "Sx=16", "--set", "ny=12", "--set",
                                 "Sz=16", "--set", "r0=3", "--set", "subdivisions=1", "--json"])
    assert r.exit_code == 0, r.output
    p = json.loads(r.output)
    steps = p["lattice"]["periods"] * p["lattice"]["T1"] * (1 + p["lattice"]["A"])
    assert p["node_updates"] == 16 * 12 * 16 * steps and p["mlups"] > 0
    assert p["wall_s_estimate"] == pytest.approx(p["node_updates"] / (p["mlups"] * 1e6))
    r = CliRunner().invoke(app, ["lattice", "--set", "C1=0", "--no-measure"])
    assert r.exit_code == 2 and "C1" in r.output
    # moduli so stiff that the explicit membrane update is unstable: a one-line error, not a traceback
    r = CliRunner().invoke(app, ["lattice", "--set", "preset=quick", "--set", "Sx=16", "--set", "ny=12", "--set",
                                 "Sz=16", "--set", "r0=3", "--set", "subdivisions=1", "--set", "tau=2", "--set",
                                 "collision=trt", "--set", "C1=0.0005"])
    assert r.exit_code == 3 and "unstable" in r.output and "Traceback" not in r.output


def test_run_rbc_reports_its_groups():
    from softprop.api import run

    r = run("rbc", {"preset": "quick", "Sx": 16, "ny": 12, "Sz": 16, "r0": 3.0, "subdivisions": 1, "periods": 1,
                    "T1_over_tR": 0.1, "collision": "trt"})
    assert r["lattice"]["groups"]["T1_over_tR"] == pytest.approx(0.1, rel=2e-2)
    assert r["params"]["collision"] == "trt" and r["params"]["T1"] >= 1


def test_half_preset_is_the_paper_point_at_half_resolution():
    """``half`` is defined by the paper preset's groups (kB/(kS r0^2), box/d0, Re, C1, T1/t_R), not by halved lattice
    values; r0 = 9 gives the paper's lattice back at tau = 2."""
    paper = groups_of(resolve_rbc_lbm({"preset": "paper"}))
    half = resolve_rbc_lbm({"preset": "half"})
    g = groups_of(half)
    assert (half.r0, half.tau, half.engine_config.collision, half.subdivisions) == (4.5, 2.0, "trt", 3)
    assert (half.Sx, half.ny, half.Sz) == (64, 24, 64)
    for k in ("Re", "C1", "kalpha_over_kS", "kB_over_kS_r0sq", "kV_over_kS"):
        assert g[k] == pytest.approx(paper[k], rel=1e-6), k
    assert g["T1_over_tR"] == pytest.approx(paper["T1_over_tR"], rel=1e-3)  # T1 rounded to whole steps
    assert g["chi"] == pytest.approx(paper["chi"], rel=0.03) and g["box_x"] == pytest.approx(paper["box_x"], rel=0.01)
    full = resolve_rbc_lbm({"preset": "half", "r0": 9.0})
    assert (full.Sx, full.ny, full.Sz) == (128, 47, 128)
    assert groups_of(full)["chi"] == pytest.approx(paper["chi"], rel=1e-12)
    assert resolve_rbc_lbm({"preset": "half", "C1": 0.06}).kS == pytest.approx(half.kS * g["C1"] / 0.06, rel=1e-9)  # C1 ~ 1/kS
    with pytest.raises(ParameterError, match="kS.*C1"):
        resolve_rbc_lbm({"preset": "half", "kS": 0.01})


def test_full_reproduce_counts_each_lattice_point_once_with_its_node_updates():
    """The size of `reproduce --full` before it starts: Fig. 1's run is a Fig. 5 point, counted once, and each
    point's node updates are those `softprop lattice` reports for it."""
    from softprop.config.lattice import plan
    from softprop.config import resolve_rbc_lbm as resolve
    from softprop.apps.reproduce import figure_points, lattice_updates

    fig5 = figure_points("fig5", {"quick": False, "engine": "lbm"})
    fig1 = figure_points("fig1", {"quick": False, "engine": "lbm"})
    n5, u5 = lattice_updates(fig5)
    assert n5 == len({p.key for p in fig5}) == 10
    assert lattice_updates(fig1 + fig5) == (n5, u5)
    one = resolve(fig5[0].kwargs["values"])
    assert lattice_updates(fig5[:1]) == (1, plan(one)["node_updates"])
    # the sickle example's Stokesian rows are not lattice points
    sickle = figure_points("sickle", {"quick": False, "engine": "lbm"})
    assert lattice_updates(sickle)[0] == len({p.key for p in sickle if p.resolved.get("model") == "rbc"})
    # the slit engine's walled points (the walled figures' default engine) have no lattice
    assert lattice_updates(figure_points("fig5", {"quick": False}))[0] == 0


def test_full_reproduce_states_the_size_of_its_slit_points(monkeypatch, tmp_path):
    """--full on the walled figures' default engine warns with the number of slit points and their periods
    before it runs anything (the sweep is stopped here at its start)."""
    import softprop.core.sweep
    from softprop.apps.reproduce import reproduce

    class Stop(Exception):
        pass

    def stop(*a, **k):
        raise Stop

    monkeypatch.setattr(softprop.core.sweep, "run_points", stop)
    with pytest.warns(UserWarning, match=r"--full runs 10 walled slit-engine point\(s\) at r0 = 9, 30 periods"):
        with pytest.raises(Stop):
            reproduce(quick=False, only=["fig1", "fig5"], out=tmp_path)
