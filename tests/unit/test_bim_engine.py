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


def test_bim_keeps_the_volume_without_the_penalty():
    """Issue 41's check through the engine: with the volume penalty off (kV_over_kS = 1e-6) the volume changes
    by <= 1e-4 in a period (the right-hand side's volume correction, hydro/bim_slit.volume_projection; without
    it the raw collocation loses 1.7% here, tests/unit/test_bim_slit.py). Observed: 6.03e-5 (RKC2 at 0.25 t_R,
    8 stages, 322 right-hand sides)."""
    s = run("rbc", {**QUICK, "engine": "bim", "kV_over_kS": 1e-6}).summary
    assert s["engine"] == "bim" and abs(s["volume_change"]) < 1e-4, s["volume_change"]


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
