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
