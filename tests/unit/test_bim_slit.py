"""The slit single layer by the Ewald-like split (hydro/bim_slit.py, docs/bim.md "The slit walls").

Measured (2026-12-24; sphere radius 0.4 (162 nodes) at the centre of the slit W = 1, box 2 x 2, smooth density):
the split changes the velocity by 1.1e-4 / 2.7e-4 relative (alpha = 10 / 12 against 8) at dx = 1/64; the grid
error at alpha = 8 falls with dx at order 1.96, 2.06 (successive differences); the wall velocity of the total
field is < 1e-8 of the free-space field there; the far field of a small sphere follows the continuum slit's
Green's function to 0.7%. The drags against Faxen's series and the free-space limit: the tests' docstrings and
docs/bim.md. The flat local sum equals the cell-list sum to 5e-8. The engine's right-hand side (SlitBimSystem):
its volume correction (zero for volume-keeping velocities; the penalty-off drift <= 1e-4 per period), the
post-step volume restoration, and its mirror equivariance.
"""
import math

import numpy as np
import pytest

from softprop.errors import ParameterError
from softprop.hydro.bim import SingleLayer, nodal_areas, solve_density, sphere_mesh
from softprop.hydro.bim_slit import SlitSingleLayer, choose_split, local_stokeslet


def _faxen(lam):
    return 1 - 1.004 * lam + 0.418 * lam**3 + 0.21 * lam**4 - 0.169 * lam**5


def _sphere(sub, a, L):
    v, faces = sphere_mesh(sub, a)
    return v, v + np.array([[L / 2], [0.0], [L / 2]]), faces


def _density(v, a):
    f = np.zeros_like(v)
    f[0] = 1.0
    return f + 0.3 * np.sin(3 * v / a)


def _oseen_at(points, x, faces, f):
    """The free-space single layer (no 1/(8 pi mu)) of f at off-surface points, 7 points per face."""
    op = SingleLayer(faces)
    area = op.geometry(x)[0]
    Y, Gw = op.far_points(x, f, area)
    r = points[:, :, None] - Y[:, None, :]
    ir = 1 / np.sqrt((r * r).sum(0))
    return (Gw[:, None, :] * ir + r * ((r * Gw[:, None, :]).sum(0) * ir**3)).sum(-1)


def _drag_K(op, x, faces, a):
    """K = 6 pi mu a U / F of the rigid translation U = e_x (GMRES density)."""
    u = np.zeros_like(x)
    u[0] = 1.0
    f, info = solve_density(op, x, u, rtol=1e-9)
    assert info["converged"]
    return 6 * math.pi * a / (f * nodal_areas(x, faces)).sum(1)[0]


def test_local_kernel_is_the_stokeslet_minus_the_smoothed_one():
    """G_local = Stokeslet of (delta - g_alpha): divergence-free, Stokeslet - G_local -> (4 alpha/sqrt(pi)) I at
    r -> 0 (the smoothed Stokeslet's regular value), and e^{-alpha^2 r^2}-short (5e-7 of the Stokeslet at
    alpha r = 4). The numba kernel at an off-surface point equals the numpy form over the far rule's points."""
    alpha = 3.0
    g = np.array([[0.3], [-1.1], [0.7]])
    rng = np.random.default_rng(0)
    for r in rng.standard_normal((5, 3)) * 0.4:
        h = 1e-5
        div = sum((local_stokeslet((r + h * e)[:, None], g, alpha) - local_stokeslet((r - h * e)[:, None], g, alpha))
                  [k, 0] / (2 * h) for k, e in enumerate(np.eye(3)))
        assert abs(div) < 1e-6 * np.abs(local_stokeslet(r[:, None], g, alpha)).max() / np.linalg.norm(r)
    r = np.array([[1e-6], [2e-6], [-1e-6]])
    ir = 1 / np.linalg.norm(r)
    oseen = g * ir + r * (r * g).sum() * ir**3
    assert np.allclose(oseen - local_stokeslet(r, g, alpha), 4 * alpha / math.sqrt(math.pi) * g, rtol=1e-5)
    far = np.array([[4 / alpha / math.sqrt(3)]] * 3)
    ir = 1 / np.linalg.norm(far)
    assert np.abs(local_stokeslet(far, g, alpha)).max() < 1e-6 * np.abs(g * ir + far * (far * g).sum() * ir**3).max()
    # the kernel (its radial factors tabulated: <= 1e-7 relative to the Stokeslet) against the closed form
    v, x, faces = _sphere(2, 0.4, 2.0)
    f = _density(v, 0.4)
    op = SlitSingleLayer(faces, 1.0, (2.0, 2.0), 1 / 16, 8.0)
    pts = np.array([[1.0], [0.0], [1.0]]) + 0.7 * np.array([[1.0, 0.0, 0.6], [0.0, 1.0, 0.0], [0.0, 0.0, 0.8]])
    got = op.local(x, f, targets=pts) * 8 * math.pi
    base = SingleLayer(faces)
    Y, Gw = base.far_points(x, f, base.geometry(x)[0])
    ref = np.stack([local_stokeslet(p[:, None] - Y, Gw, 8.0).sum(1) for p in pts.T], axis=1)
    assert np.abs(got - ref).max() < 1e-6 * np.abs(_oseen_at(pts, x, faces, f)).max()


def test_local_quadrature_against_a_finer_rule():
    """The local part's quadrature (a = 0.5, 162 nodes, alpha = 8) against Duffy (8, 16), near faces refined 3
    levels within 4 diameters (the cell-list sum). The cell-list sum with its default Duffy (4, 8) errs by 6.9e-6
    of its maximum; with the free-space n_u = 2, 1.5e-2, since G_local u varies along the Duffy ray (erfc(alpha r)).
    The flat sum (the default) applies the same rules to the same faces: the same errors (observed to 1e-8)."""
    v, x, faces = _sphere(2, 0.5, 6.0)
    f = _density(v, 0.5)
    args = (faces, 1.0, (6.0, 6.0), 1 / 16, 8.0)
    ref = SlitSingleLayer(*args, duffy=(8, 16), near_levels=3, near_factor=4.0, local_method="cells").local(x, f)
    err = {(m, d): np.abs(SlitSingleLayer(*args, duffy=d, local_method=m).local(x, f) - ref).max()
           / np.abs(ref).max() for m in ("cells", "flat") for d in ((4, 8), (2, 8))}
    assert err["cells", (4, 8)] < 2e-5 and err["cells", (2, 8)] > 100 * err["cells", (4, 8)], err
    for d in ((4, 8), (2, 8)):
        assert abs(err["flat", d] - err["cells", d]) < 1e-7, err


def deformed_rbc(sub: int):
    """(config, particle, positions (3, N), membrane force density (3, N)) of preset half's RBC at ``sub``
    subdivisions, smoothly deformed (the rest shape plus 0.2 sin of the rotated coordinates / 3): the local sums'
    common test geometry (r0 = 4.5, alpha = 0.65)."""
    from softprop.config import resolve_rbc_lbm

    cfg = resolve_rbc_lbm({"preset": "half", "engine": "bim", "subdivisions": sub})
    particle = cfg.make_particle()
    x = particle.instance(cfg.start_origin(), cfg.start_rotation())
    x = np.ascontiguousarray(x + 0.2 * np.sin(x[[1, 2, 0]] / 3))
    f = np.ascontiguousarray(particle.forces(x, np.zeros_like(x)) / nodal_areas(x, particle.faces))
    return cfg, particle, x, f


def test_flat_local_sum_equals_the_cell_list_sum():
    """The two local sums (the flat vectorised sum over every far point with polynomial radial factors, then the
    near and singular faces' own rules; the cell list with tabulated factors and faces in range) agree to the
    table's error and the truncation (the cells' faces within range + a diameter, the flat sum's points within
    range): on preset half's RBC geometry (r0 = 4.5, alpha = 0.65, a deformed shape, its membrane forces)
    5.6e-8 / 5.3e-8 of the maximum at 162 / 642 nodes. With the membrane's images in range (box 1.25, sphere
    a = 0.4, alpha = 7: the gap 0.45 to the next image is within the range 0.57), the same. The radial
    polynomials fit Q and R to 1.4e-11 of the Stokeslet at cutoff 4."""
    from softprop.hydro.bim_slit import default_alpha, radial_factors, radial_polynomials, radial_series

    cq, cr, fit = radial_polynomials(4.0)
    assert fit < 1e-10 and radial_polynomials(6.0)[2] > 1e-8  # the flat sum is refused beyond cutoff ~5
    s = np.array([0.5, 0.99])
    assert np.allclose(radial_series(s), radial_factors(s + 1e-12), rtol=1e-9)  # the series meets the closed form
    errs = []
    for sub in (2, 3):
        cfg, particle, x, f = deformed_rbc(sub)
        u = [SlitSingleLayer(particle.faces, 0.5 * cfg.ny, (cfg.Sx, cfg.Sz), 1.0, default_alpha(0.5 * cfg.ny, cfg.r0),
                             local_method=m).local(x, f) for m in ("flat", "cells")]
        errs.append(np.abs(u[0] - u[1]).max() / np.abs(u[1]).max())
    assert max(errs) < 3e-7, errs
    v, faces = sphere_mesh(2, 0.4)
    x = np.ascontiguousarray(v + np.array([[0.6], [0.0], [0.6]]))
    f = _density(v, 0.4)
    ops = [SlitSingleLayer(faces, 1.0, (1.25, 1.25), 1 / 16, 7.0, local_method=m) for m in ("flat", "cells")]
    assert ops[0]._image_shifts(x, x, ops[0].rc).shape[0] > 1  # images in range
    u = [op.local(x, f) for op in ops]
    assert np.abs(u[0] - u[1]).max() < 3e-7 * np.abs(u[1]).max(), np.abs(u[0] - u[1]).max() / np.abs(u[1]).max()


@pytest.fixture(scope="module")
def small_sphere():
    v, x, faces = _sphere(2, 0.4, 2.0)
    return x, faces, _density(v, 0.4)


def test_split_is_independent_of_alpha_and_the_grid_converges(small_sphere):
    """The velocity of a fixed density (162 nodes, a = 0.4, W = 1, box 2 x 2) as alpha varies at dx = 1/64
    (alpha dx <= 0.19): changes of 1.1e-4 (alpha 10) and 2.7e-4 (12) against alpha = 8, the size of the grid
    error there. At alpha = 8 the successive differences over dx = 1/8 .. 1/64 are 7.3e-3, 1.9e-3, 4.5e-4:
    order 1.96, 2.06 (slit.py's second-order differences in y; the staggered averages are undone)."""
    x, faces, f = small_sphere
    u = {}
    for alpha, n in ((8.0, 8), (8.0, 16), (8.0, 32), (8.0, 64), (10.0, 64), (12.0, 64)):
        u[alpha, n] = SlitSingleLayer(faces, 1.0, (2.0, 2.0), 1 / n, alpha)(x, f)
    scale = np.abs(u[8.0, 64]).max()
    for alpha in (10.0, 12.0):
        assert np.abs(u[alpha, 64] - u[8.0, 64]).max() < 5e-4 * scale, alpha
    d = [np.abs(u[8.0, n] - u[8.0, 2 * n]).max() / scale for n in (8, 16, 32)]
    orders = [math.log2(d[i] / d[i + 1]) for i in range(2)]
    assert d[2] < 1.5e-3 and all(1.5 < p < 3.0 for p in orders), (d, orders)


def test_total_field_has_no_slip_on_the_walls(small_sphere):
    """The grid problem has u = 0 on the walls and the membrane keeps cutoff/alpha from them, so the total wall
    velocity is the local part's leak: < 1e-8 of the free-space field at the same wall points (observed 1e-12
    at alpha d = 4.8, 7.5e-10 at 4.2).
    A membrane closer than cutoff/alpha is refused, naming alpha."""
    x, faces, f = small_sphere
    op = SlitSingleLayer(faces, 1.0, (2.0, 2.0), 1 / 16, 8.0)
    g = np.linspace(0.0, 2.0, 9, endpoint=False)
    X, Z = np.meshgrid(g, g, indexing="ij")
    pts = np.concatenate([np.stack([X.ravel(), np.full(X.size, s), Z.ravel()]) for s in (-1.0, 1.0)], axis=1)
    wall = op.evaluate(x, f, pts)
    free = _oseen_at(pts, x, faces, f) / (8 * math.pi)
    assert np.abs(wall).max() < 1e-8 * np.abs(free).max(), (np.abs(wall).max(), np.abs(free).max())
    # inside, the total field is the velocity of the walled problem: it vanishes toward the walls
    inner = op.evaluate(x, f, pts * np.array([[1.0], [0.5], [1.0]]))
    near = op.evaluate(x, f, pts * np.array([[1.0], [1 - 1.5 / 16], [1.0]]))
    assert np.abs(near).max() < 0.3 * np.abs(inner).max()
    with pytest.raises(ParameterError, match="alpha"):
        SlitSingleLayer(faces, 1.0, (2.0, 2.0), 1 / 16, 6.0)(x, f)  # cutoff/alpha = 0.67 > the margin 0.6


def test_parameter_errors(small_sphere):
    x, faces, f = small_sphere
    for kw, name in ((dict(dx=0.3, alpha=2.0), "half_gap"), (dict(alpha=40.0), "alpha"), (dict(cutoff=2.0), "cutoff"),
                     (dict(mean_mode="x"), "mean_mode"), (dict(box=(2.03, 2.0)), "box"), (dict(alpha=1.5), "alpha")):
        args = dict(faces=faces, half_gap=1.0, box=(2.0, 2.0), dx=1 / 16, alpha=8.0) | kw
        with pytest.raises(ParameterError, match=name):
            SlitSingleLayer(**args)
    with pytest.raises(ParameterError, match="margin"):
        choose_split(1.0, 1.2)
    alpha, dx, ny = choose_split(1.0, 0.5)
    assert alpha == 8.0 and ny == 32 and dx == 1 / 16


def test_sphere_between_walls_against_faxen_coarse():
    """A rigid sphere translating along x on the mid-plane, lambda = a/h = 0.375, 162 nodes, alpha dx = 0.5, box
    6h x 2h x 6h with the isolated sphere's plane-mean mode: K = 6 pi mu a U / F within 1% of Faxen's series
    (observed +0.22%: mostly the mesh error, about +0.6% here; the grid's is -0.09%; the converged values are
    the slow test's)."""
    lam, W = 0.375, 1.0
    a = lam * W
    alpha, dx, ny = choose_split(W, W - a)
    v, x, faces = _sphere(2, a, 6 * W)
    op = SlitSingleLayer(faces, W, (6 * W, 6 * W), dx, alpha, mean_mode="isolated")
    K = _drag_K(op, x, faces, a)
    K0 = _drag_K(SingleLayer(faces), v, faces, a)
    assert abs(K / _faxen(lam) - 1) < 1e-2, K  # observed +0.22%
    # the walls' effect itself: K0 (free space, same mesh) is 1.0054
    assert abs(K0 - 1) < 6e-3 and K0 - K > 0.3


def _green_midplane(q, w):
    """Mid-plane Fourier Green's functions (across k, along k) of the continuum slit |y| < w, mu = 1 (as
    tests/validation/test_slit_walls.py: u_y odd from L^2 u_y = i q delta', the no-slip constants solved)."""
    perp = np.tanh(q * w) / (2 * q)
    sh, ch = np.sinh(q * w), np.cosh(q * w)
    D = 1 / 4
    A, B = np.linalg.solve([[sh, w * ch], [q * ch, ch + q * w * sh]], [-D * w * sh, -D * (sh + q * w * ch)])
    return perp, -(A * q + B) / q


def _slit_ux(rho, w, along):
    """u_x at distance rho (along x or z) of a unit x point force, both on the mid-plane of the infinite slit:
    the Stokeslet plus the walls' correction (the Hankel transform of the Green's function minus its unbounded
    part; Liron & Mochon 1976 in this form)."""
    from scipy.integrate import quad
    from scipy.special import jv

    s = -1.0 if along == "x" else 1.0

    def integrand(q):
        gp, gk = _green_midplane(q, w)
        dp, dk = gp - 1 / (2 * q), gk - 1 / (4 * q)
        return q * (dp * jv(0, q * rho) + 0.5 * (dk - dp) * (jv(0, q * rho) + s * jv(2, q * rho))) / (2 * np.pi)

    return (2.0 if along == "x" else 1.0) / (8 * np.pi * rho) + quad(integrand, 1e-9, 40 / w, limit=200)[0]


def test_flow_of_a_sphere_is_the_continuum_slits_greens_function():
    """The flow of a uniform density on a small sphere (a = 0.1, 162 nodes, mid-plane, W = 1, box 10 x 10,
    isolated mode) at 0.5 from its centre along x and z and 0.75 along x against the continuum slit's Green's function
    (an independent reference for the walls: the Stokeslet plus the exact wall correction by Hankel transform)
    times the total force, plus the sphere's (a^2/6) lap G of the Stokeslet (the mean-value theorem for the
    biharmonic G; the wall part's is left out, ~0.1% here). The walls change the flow there by 25-100%.
    Observed (max): 1.65% at alpha dx = 0.5, 0.68% at 0.25 (without the unstaggering 4.3% and 1.2%); the error
    is the grid's, ~ (dx/rho)^2 in the far field; the periodic box changes the continuum's value there by
    < 0.1% (a lattice sum of its Fourier transform, box 10)."""
    W, a, L = 1.0, 0.1, 10.0
    v, x, faces = _sphere(2, a, L)
    f = np.zeros_like(x)
    f[0] = 1.0
    F = (f * nodal_areas(x, faces)).sum(1)[0]
    rows = [(0.5, "x"), (0.5, "z"), (0.75, "x")]
    pts = np.array([[L / 2 + (rho if al == "x" else 0.0), 0.0, L / 2 + (rho if al == "z" else 0.0)]
                    for rho, al in rows]).T
    ref = []
    for rho, al in rows:
        lap = (2.0 - 6.0 * (al == "x")) / rho**3 / (8 * np.pi)  # (lap G)_xx along x: 2 - 6 = -4; across: 2
        ref.append(F * (_slit_ux(rho, W, al) + a**2 / 6 * lap))
    ref = np.array(ref)
    free = np.array([F * (2.0 if al == "x" else 1.0) / (8 * np.pi * rho) for rho, al in rows])
    assert np.abs(free / ref - 1).min() > 0.2  # the walls matter here
    errs = []
    for adx in (0.5, 0.25):
        alpha, dx, ny = choose_split(W, W - a, alpha_dx=adx)
        op = SlitSingleLayer(faces, W, (L, L), dx, alpha, mean_mode="isolated")
        errs.append(np.abs(op.evaluate(x, f, pts)[0] / ref - 1).max())
    assert errs[1] < 1e-2 and errs[1] < 0.5 * errs[0], errs


def test_free_space_limit_as_the_walls_move_away():
    """Walls far (lambda = a/h = 0.1, 0.2; 162 nodes, a = 1, alpha = cutoff/(h - a), alpha dx = 0.5, box 6h,
    isolated mode): the velocity of a fixed density tends to bim.py's free-space single layer with a difference
    proportional to lambda (observed 0.092, 0.181 of it: Faxen's leading 1.004 lambda), and the drag ratio
    K / K_free (K_free = 1.0054 at this mesh: Stokes' drag to the mesh error) follows Faxen's series where it is
    exact to O(lambda^6): observed +0.10% and +0.35%."""
    a = 1.0
    v0, _, faces = _sphere(2, a, 1.0)
    free_op = SingleLayer(faces)
    K0 = _drag_K(free_op, v0, faces, a)
    assert abs(K0 - 1) < 6e-3  # Stokes' drag to the free-space mesh error
    du = []
    for lam in (0.1, 0.2):
        W = a / lam
        L = 6 * W
        v, x, _ = _sphere(2, a, L)
        alpha, dx, ny = choose_split(W, W - a)
        op = SlitSingleLayer(faces, W, (L, L), dx, alpha, mean_mode="isolated")
        assert abs(_drag_K(op, x, faces, a) / K0 / _faxen(lam) - 1) < 5e-3, lam
        f = np.zeros_like(x)
        f[0] = 1 + 0.3 * np.sin(3 * v[1])
        uf = free_op(x, f)
        du.append(np.abs(op(x, f) - uf).max() / np.abs(uf).max())
    assert 1.8 < du[1] / du[0] < 2.1 and 0.8 < du[0] / 0.1 < 1.1, du


@pytest.mark.slow
@pytest.mark.parametrize("lam", [0.25, 0.5])
def test_sphere_between_walls_converges_in_the_mesh(lam):
    """The rigid sphere on the mid-plane at subdivisions 2 / 3 / 4 (162 / 642 / 2562 nodes, alpha dx = 0.5) and
    the grid refined at 162 nodes, recomputed: the benchmark's JSON (benchmarks/bim_sphere_walls.py, the docs'
    table) is the method's output to GMRES's tolerance, and the drag converges at second order in the mesh. The
    claims against Faxen's series are tests/unit/test_bim_sphere_walls.py's, on the JSON (at lambda = 0.5 no
    reference decides: Ganatos et al. 1980 were not found)."""
    import json

    import benchmarks.bim_sphere_walls as bench
    from softprop.apps.experiments.validation import translating_sphere_bim

    cases = json.loads(bench.JSON.read_text())["cases"]
    K = {}
    for sub, adx in bench.RESOLUTIONS:
        K[sub, adx] = translating_sphere_bim(lam, sub, adx)["K"]
        assert K[sub, adx] == pytest.approx(cases[bench.case_name(lam, sub, adx)]["K"], rel=1e-8)
    d1, d2 = K[2, 0.5] - K[3, 0.5], K[3, 0.5] - K[4, 0.5]
    assert 1.5 < math.log2(d1 / d2) < 2.6, K


# -- the volume correction and the right-hand side of engine=bim (SlitBimSystem) --------------------------------

def _quick_system(correction="area", sub=2, **over):
    """Preset quick's walled RBC (r0 = 4.5, 48 x 24 x 48) on SlitBimSystem, the operator as engine=bim builds
    it; the volume penalty off."""
    from softprop.config import resolve_rbc_lbm
    from softprop.hydro.bim_slit import SlitBimSystem, default_alpha

    cfg = resolve_rbc_lbm({"preset": "quick", "engine": "bim", "subdivisions": sub, "kV_over_kS": 1e-6, **over})
    particle = cfg.make_particle()
    op = SlitSingleLayer(particle.faces, half_gap=0.5 * cfg.ny, box=(cfg.Sx, cfg.Sz), dx=1.0,
                         alpha=default_alpha(0.5 * cfg.ny, cfg.r0), mu=cfg.eta)
    x = np.ascontiguousarray(particle.instance(cfg.start_origin(), cfg.start_rotation()))
    return cfg, SlitBimSystem(particle, op, cfg.make_waveform(), volume_correction=correction), x


def test_volume_correction_vanishes_for_volume_keeping_velocities():
    """The projection onto a zero discrete volume rate leaves alone the velocities that keep the mesh volume
    exactly: rigid motions and linear divergence-free fields (V(X + t A X) = det(1 + t A) V), to round-off, on
    any mesh (here a sphere under a smooth map without symmetries). A smooth nonlinear divergence-free field has
    a discrete flux of the flat mesh's O(h^2), and so does its correction (observed ratios 4.6 and 4.2 over
    162 / 642 / 2562 nodes). A dilation is corrected to a zero rate; the area metric's correction is a uniform
    normal velocity (g_a / A_a is the mean area-weighted normal, of length ~1: the normal correction varies by
    4.6% / 1.3% / 0.34% of its mean over the nodes)."""
    from softprop.hydro.bim import nodal_normals, volume_gradient
    from softprop.hydro.bim_slit import volume_projection
    from softprop.models.particles.mesh import volume

    rng = np.random.default_rng(3)
    A = rng.standard_normal((3, 3))
    A -= np.trace(A) / 3 * np.eye(3)
    sizes = []
    for sub in (2, 3):
        v, faces = sphere_mesh(sub, 2.0)
        x = np.ascontiguousarray(v + 0.3 * np.stack([np.sin(v[1] + 0.3), np.cos(v[2]), np.sin(v[0] * v[1])])
                                 + np.array([[5.0], [0.3], [-1.0]]))
        c = x.mean(axis=1, keepdims=True)
        rigid = np.array([[0.3], [-0.7], [0.2]]) + np.cross(np.array([0.4, 1.1, -0.5]), (x - c).T).T
        for u in (rigid, A @ (x - c) + rigid):
            for metric in ("area", "nodes"):
                w, rate = volume_projection(x, faces, u, metric)
                assert np.abs(w - u).max() < 1e-13 * np.abs(u).max(), (sub, metric)
        smooth = np.stack([np.sin(x[1]), np.sin(x[2]), np.sin(x[0])])  # divergence-free
        w, rate = volume_projection(x, faces, smooth)
        sizes.append(np.abs(w - smooth).max())
        w, rate = volume_projection(x, faces, x - c)  # a dilation: the volume rate 3 V
        assert rate == pytest.approx(3 * volume(x, faces), rel=1e-12)
        assert abs((volume_gradient(x, faces) * w).sum()) < 1e-12 * rate
        dn = ((w - (x - c)) * nodal_normals(x, faces)).sum(0)
        assert np.ptp(dn) < 0.1 * np.abs(dn).mean()
    assert sizes[0] / sizes[1] > 3.0, sizes


def test_volume_correction_keeps_the_volume_without_the_penalty():
    """Issue 41's check: with the volume penalty off (kV_over_kS = 1e-6) the volume changes by <= 1e-4 per
    period. Preset quick at 162 nodes, one period at T1 = 2 t_R (RKC2 at 0.25 t_R, the engine's step; 8
    stages): with the correction, observed 6.0e-5 (the scheme's own error on V; the projected rate is zero);
    without it the raw collocation loses 1.7% (the check can fail). The forward v/u~ is the same to 1e-4
    (observed 1e-6)."""
    import numba

    from softprop.hydro.integrators import RKC2
    from softprop.models.particles.mesh import volume

    def one_period(corr):
        cfg, system, x = _quick_system(corr, T1_over_tR=2.0)
        rate = system.max_rate(x)
        V0 = volume(x, system.op.faces)
        for sec in system.waveform.sections():
            n = int(math.ceil((sec.t1 - sec.t0) / (0.25 * cfg.t_R) - 1e-9))
            h = (sec.t1 - sec.t0) / n
            scheme = RKC2.for_rate(h, rate)
            xc = x[0].mean()
            for k in range(n):
                x = np.ascontiguousarray(scheme.step(lambda t, y: system.velocity(y, sec.amplitude), 0.0, x, h)[0])
            if sec.index == 0:
                vu = (x[0].mean() - xc) / (sec.amplitude * (sec.t1 - sec.t0))
        return volume(x, system.op.faces) / V0 - 1, vu

    threads = numba.get_num_threads()
    numba.set_num_threads(1)  # ~3x faster than two threads on a loaded 2-core machine (small mesh)
    try:
        out = {corr: one_period(corr) for corr in ("area", None)}
    finally:
        numba.set_num_threads(threads)
    assert abs(out["area"][0]) < 1e-4 and abs(out[None][0]) > 1e-2, out
    assert abs(out["area"][1] - out[None][1]) < 1e-4 * out[None][1], out


def test_bim_right_hand_side_is_mirror_equivariant():
    """y -> -y (the walls' mid-plane) maps the velocities accordingly: the node velocities of the mirrored shape
    are the mirrored velocities (to round-off: the Gaussians, the grid in y, the stencils and the walls are
    symmetric about the mid-plane; the volume correction is a mirror-covariant projection). The mesh maps onto
    itself under the mirror as a relabelling of its nodes. The same shape unmirrored moves otherwise (the check
    can fail)."""
    from scipy.spatial import cKDTree

    cfg, system, x0 = _quick_system()
    m0 = x0 * np.array([[1.0], [-1.0], [1.0]])
    dist, perm = cKDTree(x0.T).query(m0.T)
    assert dist.max() < 1e-9 and np.array_equal(np.sort(perm), np.arange(x0.shape[1]))
    X = x0 + 0.2 * np.random.default_rng(0).standard_normal(x0.shape)  # a shape without the symmetry
    Y = np.empty_like(X)
    Y[:, perm] = X * np.array([[1.0], [-1.0], [1.0]])
    amp = cfg.u1
    v = system.velocity(np.ascontiguousarray(X), amp).copy()
    w = system.velocity(np.ascontiguousarray(Y), amp)[:, perm]
    mirror = np.array([[1.0], [-1.0], [1.0]])
    assert np.abs(w - v * mirror).max() < 1e-10 * np.abs(v).max(), np.abs(w - v * mirror).max() / np.abs(v).max()
    assert system.last_correction > 0
    u = system.velocity(np.ascontiguousarray(X), amp)
    assert np.abs(u[:, perm] - v * mirror).max() > 1e-3 * np.abs(v).max()


def test_restore_volume_projects_positions_onto_a_volume():
    """The post-step projection (restore_volume: Newton steps along the volume gradient) returns the target volume
    to round-off from a 3e-4 error in two steps (one leaves the square of it, ~3e-8), by a displacement normal to
    the surface and uniform in the area metric, and leaves a mesh of the target volume in place."""
    from softprop.hydro.bim import nodal_normals
    from softprop.hydro.bim_slit import restore_volume
    from softprop.models.particles.mesh import volume

    v, faces = sphere_mesh(3, 2.0)
    x = np.ascontiguousarray(v + 0.3 * np.stack([np.sin(v[1] + 0.3), np.cos(v[2]), np.sin(v[0] * v[1])]))
    V0 = volume(x, faces)
    y = x + 1e-4 * (x - x.mean(axis=1, keepdims=True))
    assert abs(volume(restore_volume(y, faces, V0), faces) / V0 - 1) < 1e-14
    one = abs(volume(restore_volume(y, faces, V0, iterations=1), faces) / V0 - 1)
    assert 1e-12 < one < 1e-6  # Newton: ~ the square of the 3e-4
    d = restore_volume(y, faces, V0) - y
    n = nodal_normals(y, faces)
    dn = (d * n).sum(0)
    assert np.abs(d - dn * n).max() < 0.05 * np.abs(dn).max() and np.ptp(dn) < 0.1 * np.abs(dn).mean()
    assert np.abs(restore_volume(x, faces, V0) - x).max() < 1e-14


def test_volume_correction_refuses_an_unknown_metric():
    from softprop.hydro.bim_slit import SlitBimSystem, volume_projection

    with pytest.raises(ParameterError, match="volume_correction"):
        SlitBimSystem(None, None, None, volume_correction="mean")
    v, faces = sphere_mesh(1)
    with pytest.raises(ParameterError, match="metric"):
        volume_projection(v, faces, v, "x")


def test_docs_tables_are_generated_from_the_benchmark_json():
    """docs/bim.md's volume and cost tables are benchmarks/bim_slit.py's and benchmarks/bim_cost.py's tables of
    their JSON (regenerate with ``python -m benchmarks.bim_slit --docs`` and ``python -m benchmarks.bim_cost
    --docs``), and the JSON holds what the docs claim: the penalty-off check passes at 162 and 642 nodes with the
    correction and fails without it, the flat local sum is faster than the cell list, and the ewald sum equals the
    flat one and is the faster from 2562 nodes."""
    import json
    import re
    from pathlib import Path

    from benchmarks.bim_cost import EWALD_JSON, JSON as COST, ewald_table, table
    from benchmarks.bim_slit import JSON_VOLUME, volume_tables

    doc = (Path(__file__).resolve().parents[2] / "docs" / "bim.md").read_text()

    def block(mark):
        m = re.search(rf"<!-- {mark} -->\n(.*?)\n<!-- /{mark} -->", doc, re.S)
        return None if m is None else m.group(1).strip()

    vol = json.loads(JSON_VOLUME.read_text())
    fine = json.loads(JSON_VOLUME.with_name("bim_volume_2562.json").read_text())
    static, runs = volume_tables(vol, fine)
    cost = json.loads(COST.read_text())
    assert block("bim-volume-static") == static.strip() and block("bim-volume-runs") == runs.strip()
    ewald = json.loads(EWALD_JSON.read_text())
    assert block("bim-cost") == table(cost).strip() and block("bim-ewald") == ewald_table(ewald).strip()
    for r in vol["rows"]:
        if r["sections"] == 2:
            assert (abs(r["volume_change"]) <= 1e-4) == (r["correction"] is not None), r
    assert all(r["ratio_cells_over_flat"] > 1 for r in cost["rows"])
    # the ewald sum is the flat one's to 1e-6, and the faster from 2562 nodes
    assert all(r["deviation_from_flat"] < 1e-6 for r in ewald["rows"])
    assert all(r["ratio_flat_over_ewald"] > 1 for r in ewald["rows"] if r["nodes"] >= 2562)


def test_capsule_between_far_walls_tends_to_the_free_space_capsule():
    """The capsule in shear through the bim engine's slit single layer (plane Couette flow between walls at
    y = +-W moving with the shear; docs/bim.md "The capsule between far walls"): Neo-Hookean, 162 nodes, Ca = 0.2,
    strain 4, the same Heun steps as the free-space capsule. Confinement deforms it more (D(W=3) > D(W=6) >
    D_free; measured 0.5444, 0.5285, 0.5276 at alpha dx = 0.5), and at W = 6 r0 the slit operator's D is within
    0.5% of the free-space operator's (measured +0.17%; the grid-converged wall excess, benchmarks/
    bim_capsule_walls.py, falls as W^-3)."""
    from softprop.apps.experiments.validation import capsule_shear_bim

    free = capsule_shear_bim()
    far, near = capsule_shear_bim(half_gap=6.0), capsule_shear_bim(half_gap=3.0)
    assert far["grid"] == [42, 21, 42] and far["alpha_dx"] <= 0.5
    assert near["D"] > far["D"] > free["D"], (near["D"], far["D"], free["D"])
    assert far["D"] - free["D"] < 5e-3 * free["D"]
    assert abs(far["angle_deg"] - free["angle_deg"]) < 1.0
    with pytest.raises(ParameterError, match="^margin"):
        capsule_shear_bim(half_gap=1.2)


def test_capsule_walls_table_is_generated_from_its_json_and_holds_its_claims():
    """docs/bim.md's capsule-between-walls block is benchmarks/bim_capsule_walls.py's table of its JSON, and the
    JSON holds what the docs say: at every wall distance D converges monotonically in the grid (successive
    differences of one sign, shrinking); by either extrapolation (D = D_inf + c h^p, p = 1 or 2) the excess over
    the free-space D is positive and falls with W, at exponents within [2.2, 3.5] (the W^-3 of a force-free
    particle's wall correction); the study's box (4W) changes D by < 1e-4; and the finest grid's volume change at
    the farthest walls is within 10% of the free-space operator's (the grid's own volume error vanishes, leaving the surface quadrature's)."""
    import json
    import re
    from pathlib import Path

    from benchmarks.bim_capsule_walls import JSON, box_table, table

    data = json.loads(JSON.read_text())
    doc = (Path(__file__).resolve().parents[2] / "docs" / "bim.md").read_text()
    for mark, body in (("bim-capsule-walls", table(data)), ("bim-capsule-box", box_table(data))):
        m = re.search(rf"<!-- {mark} -->\n(.*?)\n<!-- /{mark} -->", doc, re.S)
        assert m is not None and m.group(1).strip() == body.strip(), mark
    # the study's box (4W) is converged beyond the wall effect it measures: 4e-5 against 0.019 at W = 3
    box = sorted(data["box"], key=lambda r: r["box"])
    assert abs(box[0]["D"] - box[-1]["D"]) < 1e-4
    for nodes, a in data["analysis"].items():
        for g in a["gaps"]:
            d = g["differences"]
            assert all(x > 0 for x in d) and all(abs(x) > abs(y) for x, y in zip(d, d[1:])), (nodes, g)
        for p in ("1", "2"):
            fits = [g["fits"][p] for g in a["gaps"]]
            assert all(f["excess"] > 0 for f in fits), (nodes, p, fits)
            assert all(f0["excess"] > f1["excess"] for f0, f1 in zip(fits, fits[1:])), (nodes, p, fits)
            assert all(2.2 <= f["exponent"] <= 3.5 for f in fits[1:]), (nodes, p, fits)
        runs = [r for r in data["runs"] if r["nodes"] == int(nodes) and r["half_gap"] is not None]
        far = max(r["half_gap"] for r in runs)
        fine = min((r for r in runs if r["half_gap"] == far), key=lambda r: r["alpha_dx"])
        if int(nodes) == 162:
            assert abs(fine["volume_change"] / a["free"]["volume_change"] - 1) < 0.1, (nodes, fine)
