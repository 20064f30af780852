"""engine=bim (issue 41): the walled membrane by the boundary-integral method through the engine registry, run by
the same loop, checkpoints and summary as the slit engine."""
from __future__ import annotations

import numpy as np
import pytest

from softprop.api import resolve, run
from softprop.errors import ParameterError

QUICK = {"preset": "quick", "periods": 1, "T1_over_tR": 2.0}


@pytest.fixture(scope="module")
def pair():
    bim = run("rbc", {**QUICK, "engine": "bim"}).summary
    slit = run("rbc", {**QUICK, "engine": "slit"}).summary
    return bim, slit


def test_bim_run_reports_its_key_and_split(pair):
    bim, _ = pair
    assert bim["engine"] == "bim" and bim["method"] == "bim"
    assert bim["params"]["engine"] == "bim"
    # the default split: alpha = 4 / (ny/2 - 1.3 r0) on the quick preset's 24-node gap, r0 = 4.5
    assert bim["lattice"]["bim_alpha"] == pytest.approx(4.0 / (12.0 - 1.3 * 4.5))
    assert np.isfinite(bim["dx"]).all() and abs(bim["volume_change"]) < 5e-3


def test_bim_cell_lags_less_than_the_immersed_boundarys(pair):
    """The immersed boundary's cell is hydrodynamically larger than its nodes (a_h = R + 0.51 dx with peskin4,
    benchmarks/sphere_walls.py), so between the walls it lags the flow more: its forward v/u~ is below the
    boundary-integral cell's, by a few percent at r0 = 4.5; the shapes agree otherwise."""
    bim, slit = pair
    vb, vs = bim["v_over_u"][0], slit["v_over_u"][0]
    assert 0.0 < vb - vs < 0.05 * vs
    assert abs(bim["dy_over_d0"][0] - slit["dy_over_d0"][0]) < 0.02


def test_bim_engine_restores_the_volume_without_the_penalty(monkeypatch):
    """Issue 41's volume check through the engine, with the volume penalty off (kV_over_kS = 1e-6). The raw
    collocated single layer does not conserve the volume (4.1% per period at 162 nodes, docs/bim.md): the method's
    own conservation is not met, and this test does not claim it. What the engine guarantees is its two
    corrections (decision 54): the right-hand side's projection onto a zero discrete volume rate and
    ``BimEngine.step``'s restoration of each step's start volume; together they keep the volume to round-off.
    With the restoration disabled the same period keeps the time scheme's error on the volume (the projection
    alone: below 1e-4, observed 6e-5, tests/unit/test_bim_slit.py), so the restoration is what reaches round-off."""
    import softprop.hydro.bim_slit as bs

    params = {**QUICK, "engine": "bim", "kV_over_kS": 1e-6}
    s = run("rbc", params).summary
    assert s["engine"] == "bim" and abs(s["volume_change"]) < 1e-12, s["volume_change"]
    monkeypatch.setattr(bs, "restore_volume", lambda x, faces, target, metric: x)
    projected = run("rbc", params).summary["volume_change"]
    assert 1e-9 < abs(projected) < 1e-4, projected


def test_done_when_the_cli_runs_the_bim_engine_and_reports_it():
    """Issue 41's "Done when": ``softprop run rbc --set engine=bim --set preset=... --set periods=1 --json`` runs
    and reports ``engine: bim`` (preset quick at T1 = 2 t_R here, the CI's budget; preset half is the same code
    at a longer period)."""
    import json

    from typer.testing import CliRunner

    from softprop.cli import app

    r = CliRunner().invoke(app, ["run", "rbc", "--set", "engine=bim", "--set", "preset=quick", "--set", "periods=1",
                                 "--set", "T1_over_tR=2", "--json"])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert d["engine"] == "bim" and d["params"]["engine"] == "bim" and len(d["dx"]) == 1
    assert np.isfinite(d["dx_over_d0"]) and abs(d["volume_change"]) < 1e-12


def test_the_capsule_runs_on_the_bim_engine():
    """The walled capsule (issue 41 item 1: "for the membrane models (rbc, capsule)") on engine=bim, at 162 nodes
    and a short period (T1 1/40 of the capsule's default, ~0.9 t_R, to fit the default suite): the run keeps its
    volume (the engine's projection and restoration), lags the centre-line flow on both strokes by the same few
    percent (the capsule is a sphere at rest: nearly no shape asymmetry between the strokes in so short a period)
    and its net step is a small fraction of the stroke."""
    T1 = resolve("capsule", {}).flow.T1 / 40
    s = run("capsule", {"engine": "bim", "periods": 1, "subdivisions": 2, "T1": T1}).summary
    assert s["engine"] == "bim" and abs(s["volume_change"]) < 1e-12, s["volume_change"]
    v = np.asarray(s["v_over_u"], float)
    assert v.shape == (2,) and np.all((0.8 < v) & (v < 1.0)) and abs(v[0] - v[1]) < 0.01 * v[0], v
    assert abs(s["dx_over_d0"]) < 0.01, s["dx_over_d0"]


def test_bim_keys_belong_to_bim():
    with pytest.raises(ParameterError, match="bim_alpha: belongs to engine=bim"):
        resolve("rbc", {"engine": "slit", "bim_alpha": 0.5})
    # the time scheme is shared by the quasi-steady engines, and refused on the lattice
    assert resolve("rbc", {"engine": "bim", "integrator": "heun"}).engine_config.integrator == "heun"
    with pytest.raises(ParameterError, match="integrator: belongs to engine=slit"):
        resolve("rbc", {"engine": "lbm", "integrator": "heun"})


def test_bim_refuses_a_split_that_does_not_fit_the_channel():
    with pytest.raises(ParameterError, match="bim_alpha"):
        run("rbc", {**QUICK, "engine": "bim", "bim_alpha": 0.05})


def test_slit_and_lattice_hashes_ignore_the_bim_key():
    for engine in ("slit", "lbm"):
        assert "bim_alpha" not in resolve("rbc", {"engine": engine}).as_dict()


def test_a_state_at_the_wall_is_a_step_failure_not_a_parameter():
    """A state whose membrane comes within the split's local range of a wall (a stage inside a step, or an orbit
    search's trial state) is the run failing, not the user's parameter: the engine raises StepFailure (the loop's
    numerical stop, its last state written; an orbit search refuses the trial), with the reason in one line. At
    the build, the same condition on the start shape stays a ParameterError on bim_alpha (above)."""
    from softprop.engines.bim import make
    from softprop.engines.protocol import StepFailure

    cfg = resolve("rbc", {**QUICK, "engine": "bim"})
    eng = make(cfg)
    x = eng.particle.instance(cfg.start_origin(), cfg.start_rotation())
    op = eng.system.op
    for gap in (0.5 * op.rc, -0.1):  # within the local range; through the wall
        xs = x.copy()
        xs[1] += op.W - xs[1].max() - gap
        with pytest.raises(StepFailure, match="bim_alpha") as e:
            eng.step(0.0, xs, float(cfg.T1))
        assert "\n" not in str(e.value)
    assert "reaches a wall" in str(e.value) and "inf" not in str(e.value)


def test_bim_grid_refines_the_smooth_part_alone_and_keeps_every_hash():
    """``bim_grid`` (the grid floor, docs/bim.md "The grid floor"): at its default the key is not in a run's
    parameters (every committed bim run keeps its hash and checkpoint); at k the smooth part's grid has k times the
    lattice's cells per axis in the same box and walls, with the same split, so that only the grid's error
    changes; a split finer than the grid is refused naming bim_alpha."""
    from softprop.engines.bim import make

    base = resolve("rbc", {"preset": "half", "engine": "bim"})
    assert "bim_grid" not in base.as_dict()
    two = resolve("rbc", {"preset": "half", "engine": "bim", "bim_grid": 2})
    assert two.as_dict()["bim_grid"] == 2
    o1, o2 = make(base).system.op, make(two).system.op
    assert (o2.Sx, o2.ny, o2.Sz) == (2 * o1.Sx, 2 * o1.ny, 2 * o1.Sz) and o2.dx == 0.5
    assert (o2.W, o2.Lx, o2.Lz, o2.alpha) == (o1.W, o1.Lx, o1.Lz, o1.alpha)
    with pytest.raises(ParameterError, match="^bim_alpha: must be <= 1 per grid spacing"):
        make(resolve("rbc", {"preset": "half", "engine": "bim", "bim_alpha": 1.5}))
    assert make(resolve("rbc", {"preset": "half", "engine": "bim", "bim_alpha": 1.5, "bim_grid": 2})).system.op.alpha \
        == 1.5
    with pytest.raises(ParameterError, match="^bim_grid: must be in"):
        resolve("rbc", {"engine": "bim", "bim_grid": 5})


def test_the_engines_grid_error_falls_at_second_order():
    """The disturbance velocity of a deformed cell (preset quick, 162 nodes, its forces) on the smooth part's grid
    at bim_grid = 1, 2, 3 (alpha dx = 0.65, 0.33, 0.22): the grid's error at the engine's default is ~2.6% of the
    largest disturbance velocity (max norm; measured 2.59% against grid 3, 0.35% for grid 2), and the three give
    an observed order near 2 (measured 2.2): the grid floor docs/bim.md reports for the walled rows."""
    from scipy.optimize import brentq

    from softprop.engines.bim import make

    v = {}
    for k in (1, 2, 3):
        cfg = resolve("rbc", {"preset": "quick", "engine": "bim", "C1": 0.12, "subdivisions": 2, "bim_grid": k})
        system = make(cfg).system
        x = np.ascontiguousarray(system.particle.instance(cfg.start_origin(), cfg.start_rotation()))
        c = x.mean(axis=1, keepdims=True)
        x = c + (x - c) * (1.0 + 0.1 * np.sin((x[0:1] - c[0:1]) / 3.0))
        v[k] = system.disturbance(x, system.particle.forces(x))
    scale = np.abs(v[3]).max()
    e1, e2 = np.abs(v[1] - v[3]).max() / scale, np.abs(v[2] - v[3]).max() / scale
    assert 0.01 < e1 < 0.05 and e2 < e1 / 4, (e1, e2)
    # e_k = E (k^-p - 3^-p): the ratio e1 / e2 fixes p
    p = brentq(lambda q: (1 - 3.0**-q) / (2.0**-q - 3.0**-q) - e1 / e2, 0.5, 6.0)
    assert 1.5 < p < 3.0, p
