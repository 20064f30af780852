"""The band between two Ewald splits by Gaussian gridding (hydro/ewald_band.py) and the local sum built on it
(``local_method="ewald"`` of hydro/bim_slit.SlitSingleLayer, ``bim_local=ewald`` of the engine; docs/bim.md "The
local part split once more").

Measured (2026-12-25): against the direct real-space sum of K = G_local(alpha) - G_local(alpha2) over 200 random
sources at 150 targets (alpha = 0.65, alpha2 = 1.6), 2.3e-4 / 2.0e-7 / 2.3e-11 of the maximum at cutoff 3 / 4 / 5
(the estimate exp(-cutoff^2) up to the kernel's scale: 1.2e-4, 1.1e-7, 1.4e-11); with a short period along x,
1.9e-7. The ewald local sum equals the flat one to within 3e-7 of the maximum on preset half's RBC at 162 and 642
nodes for alpha2 = 1.5 and 4 alpha (and to 1.3e-7 .. 1.8e-7 at 642-10242 nodes at the engine's alpha2:
benchmarks/data/bim_ewald.json).
"""
import math

import numpy as np
import pytest

from softprop.errors import ParameterError
from softprop.hydro.bim_slit import local_stokeslet
from softprop.hydro.ewald_band import EwaldBand, band_multiplier

QUICK = {"preset": "quick", "periods": 1, "T1_over_tR": 2.0, "engine": "bim"}


def _direct(T, Y, Q, alpha, alpha2, shifts=((0.0, 0.0, 0.0),)):
    out = np.zeros_like(T)
    for sh in shifts:
        for m in range(Y.shape[1]):
            r = T - (Y[:, m] + np.asarray(sh))[:, None]
            g = np.repeat(Q[:, m:m + 1], T.shape[1], 1)
            out += local_stokeslet(r, g, alpha) - local_stokeslet(r, g, alpha2)
    return out


@pytest.fixture(scope="module")
def cloud():
    rng = np.random.default_rng(1)
    return 2.0 * rng.normal(size=(3, 200)), rng.normal(size=(3, 200)), 2.0 * rng.normal(size=(3, 150))


def test_the_band_equals_its_direct_sum_to_the_cutoffs_accuracy(cloud):
    """The gridded band against the direct sum of the same kernel: the error follows exp(-cutoff^2), the one
    exponent that sets the grid, the window and the box (2.3e-4, 2.0e-7, 2.3e-11 at cutoff 3, 4, 5)."""
    Y, Q, T = cloud
    ref = _direct(T, Y, Q, 0.65, 1.6)
    scale = np.abs(ref).max()
    errs = [np.abs(EwaldBand(0.65, 1.6, cutoff=c)(Y, Q, T) - ref).max() / scale for c in (3.0, 4.0, 5.0)]
    for c, e in zip((3.0, 4.0, 5.0), errs):
        assert e < 10 * math.exp(-c * c), errs
    assert errs[0] > 1e2 * errs[1] > 1e5 * errs[2], errs  # the exponential convergence itself


def test_a_short_period_is_summed_over_its_images(cloud):
    """Along an axis whose period is shorter than the extent plus the range, the band is the periodic sum (every
    image within range of a target), to the free box's accuracy (1.9e-7: the window keeps its reach at the
    periodic axis's finer spacing)."""
    Y, Q, T = cloud
    L = 9.0
    band = EwaldBand(0.65, 1.6, periods=(L, None, None))
    ref = _direct(T, Y, Q, 0.65, 1.6, [(k * L, 0.0, 0.0) for k in range(-3, 4)])
    u = band(Y, Q, T)
    lo, h, n = band.box(Y, T)
    assert n[0] * h[0] == pytest.approx(L) and n[1] * h[1] > 9.0 and h[0] < h[1]
    assert np.abs(u - ref).max() < 5e-7 * np.abs(ref).max()


def test_the_multiplier_is_regular_at_zero_and_matches_its_series():
    """8 pi (ghat(k/alpha2) - ghat(k/alpha)) / k^2 is O(k^2) at small k (no k = 0 mode), its series
    pi k^2 (1/alpha^4 - 1/alpha2^4) / 4 to leading order; 0 at k = 0."""
    a, a2 = 0.65, 1.6
    k2 = np.array([1e-8, 1e-6, 1e-4])
    series = math.pi * k2 * (1 / a**4 - 1 / a2**4) / 4
    assert np.allclose(band_multiplier(k2, a, a2), series, rtol=1e-3)
    assert band_multiplier(np.zeros(1), a, a2)[0] == 0.0
    k2 = np.array([0.5, 3.0])
    g = lambda q2: (1 + q2 / 4) * np.exp(-q2 / 4)  # noqa: E731
    assert np.allclose(band_multiplier(k2, a, a2), 8 * math.pi * (g(k2 / a2**2) - g(k2 / a**2)) / k2, rtol=1e-12)


def test_the_band_refuses_an_inverted_split():
    with pytest.raises(ParameterError, match="^alpha2: must be a finite number in"):
        EwaldBand(1.0, 0.5)
    with pytest.raises(ParameterError, match="^cutoff: must be in"):
        EwaldBand(0.5, 1.0, cutoff=2.0)


def test_the_ewald_local_sum_equals_the_flat_sum():
    """The same far-rule sum split at a second alpha2 (short part by cells, band gridded) against the flat sum:
    on preset half's RBC (r0 = 4.5, alpha = 0.65, a deformed shape, its membrane forces) at 162 and 642 nodes,
    for alpha2 = 1.5 and 4 alpha, within 3e-7 of the maximum; with the membrane's images in range (box 1.25,
    sphere a = 0.4, alpha = 7) of the band (alpha2 = 17.5: 4.1e-7) and of the short part too (alpha2 = 8.4)."""
    from softprop.hydro.bim import sphere_mesh
    from softprop.hydro.bim_slit import SlitSingleLayer, default_alpha

    from .test_bim_slit import deformed_rbc

    errs = []
    for sub in (2, 3):
        cfg, particle, x, f = deformed_rbc(sub)
        alpha = default_alpha(0.5 * cfg.ny, cfg.r0)
        args = (particle.faces, 0.5 * cfg.ny, (cfg.Sx, cfg.Sz), 1.0, alpha)
        ref = SlitSingleLayer(*args).local(x, f)
        for ratio in (1.5, 4.0):
            op = SlitSingleLayer(*args, local_method="ewald", ewald_alpha=ratio * alpha)
            assert op.ewald_alpha == ratio * alpha
            errs.append(np.abs(op.local(x, f) - ref).max() / np.abs(ref).max())
    assert max(errs) < 3e-7, errs
    v, faces = sphere_mesh(2, 0.4)
    x = np.ascontiguousarray(v + np.array([[0.6], [0.0], [0.6]]))
    f = np.ascontiguousarray(v + 0.3 * np.sin(3 * v / 0.4))
    ops = [SlitSingleLayer(faces, 1.0, (1.25, 1.25), 1 / 16, 7.0, local_method=m) for m in ("flat", "ewald")]
    assert ops[1]._image_shifts(x, x, ops[1].rc).shape[0] > 1  # images in range of the band
    u = [op.local(x, f) for op in ops]
    assert np.abs(u[0] - u[1]).max() < 1e-6 * np.abs(u[0]).max()  # 4.1e-7 measured
    # alpha2 close to alpha: the short part's own range reaches the images too (its shifted targets)
    near = SlitSingleLayer(faces, 1.0, (1.25, 1.25), 1 / 16, 7.0, local_method="ewald", ewald_alpha=8.4)
    assert near._image_shifts(x, x, near.cutoff / near.ewald_alpha).shape[0] > 1
    assert np.abs(near.local(x, f) - u[0]).max() < 1e-6 * np.abs(u[0]).max()
    with pytest.raises(ParameterError, match="^ewald_alpha: must be"):
        SlitSingleLayer(faces, 1.0, (1.25, 1.25), 1 / 16, 7.0, local_method="ewald", ewald_alpha=5.0)


def test_bim_local_ewald_is_the_engines_same_velocity_and_keeps_every_hash():
    """``bim_local`` (engine=bim): at its default (flat) the key is not in a run's parameters (every committed bim
    run keeps its hash); ewald takes alpha2 = max(2 alpha, 0.55 / the rest mesh's mean edge), and the engine's
    right-hand side at preset quick's start shape equals the flat engine's within 1e-6 relative."""
    from softprop.api import resolve
    from softprop.engines.bim import EWALD_ALPHA_EDGE, make
    from softprop.models.particles.mesh import mean_edge_length

    assert "bim_local" not in resolve("rbc", QUICK).as_dict()
    cfg = resolve("rbc", {**QUICK, "bim_local": "ewald"})
    assert cfg.as_dict()["bim_local"] == "ewald"
    flat, ewald = make(resolve("rbc", QUICK)).system, make(cfg).system
    p = cfg.make_particle()
    assert ewald.op.local_method == "ewald" and flat.op.ewald_alpha is None
    assert ewald.op.ewald_alpha == pytest.approx(max(2 * ewald.op.alpha,
                                                     EWALD_ALPHA_EDGE / mean_edge_length(p.instance(), p.faces)))
    x = np.ascontiguousarray(p.instance(cfg.start_origin(), cfg.start_rotation()))
    x = np.ascontiguousarray(x + 0.1 * np.sin(x[[1, 2, 0]] / 3))
    u = [s.velocity(x, cfg.u1) for s in (flat, ewald)]
    assert np.abs(u[1] - u[0]).max() < 1e-6 * np.abs(u[0]).max()
    with pytest.raises(ParameterError, match="^bim_local: must be one of"):
        resolve("rbc", {**QUICK, "bim_local": "cells"})


@pytest.mark.slow
def test_bim_local_ewald_runs_the_flat_runs_cell():
    """A whole run (preset quick, one period at T1 = 2 t_R) with bim_local = ewald ends at the flat run's
    displacement and shape within 1e-6 relative, and reports its sum."""
    from softprop.api import run

    flat, ewald = run("rbc", QUICK).summary, run("rbc", {**QUICK, "bim_local": "ewald"}).summary
    assert ewald["engine_info"]["local_method"] == "ewald" and flat["engine_info"]["ewald_alpha"] is None
    assert np.allclose(ewald["dx"], flat["dx"], rtol=1e-6, atol=1e-9)
    assert np.allclose(ewald["dy_over_d0"], flat["dy_over_d0"], rtol=1e-6, atol=1e-9)
