"""The rectangular duct (issue 39 item 4; docs/lbm.md "The rectangular duct", decision 49): the analytic series
of softprop.flows.domain against a finite-difference Poisson solve and its limits, the lattice channel with
halfway bounce-back in y and z against the series (second order, the slit limit), the immersed boundary cut by
the z walls, the drive, the config keys (``domain``, ``aspect``; hashes of the slit unchanged; the slit engine
refuses a duct) and a short RBC run in the duct."""
from __future__ import annotations

import math

import numpy as np
import pytest

from softprop.errors import ParameterError
from softprop.flows.domain import DOMAINS, Domain, make_domain

#: the lattice checks: TRT at tau = 1 (its magic parameter puts a plane wall exactly halfway, so what is left is
#: the duct's own second-order error), a body force for u_c = 0.01 (Mach 0.017)
TAU, U_C = 1.0, 0.01


def fd_poisson(H: float, W: float, ny: int, nz: int) -> tuple:
    """eta u / f on a cell-centred ny x nz grid over the duct (-H/2, H/2) x (-W/2, W/2): the 5-point Laplacian,
    u = 0 halfway between the outermost cells and their mirror images (ghost = -interior, second order). The
    node coordinates (ny,), (nz,) and the solution (ny, nz)."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    def second_difference(n, h):
        d = np.full(n, -2.0)
        d[0] = d[-1] = -3.0  # the ghost cell mirrors the value with the opposite sign
        return sp.diags([np.ones(n - 1), d, np.ones(n - 1)], [-1, 0, 1]) / h**2

    hy, hz = H / ny, W / nz
    L = sp.kron(second_difference(ny, hy), sp.identity(nz)) + sp.kron(sp.identity(ny), second_difference(nz, hz))
    u = spla.spsolve(L.tocsc(), -np.ones(ny * nz)).reshape(ny, nz)
    return (np.arange(ny) + 0.5) * hy - 0.5 * H, (np.arange(nz) + 0.5) * hz - 0.5 * W, u


@pytest.mark.parametrize("aspect", [1.0, 2.0, 0.5])
def test_the_series_is_the_finite_difference_poisson_solution(aspect):
    """The duct's series (shape = eta u / f) against an independent second-order finite-difference solve of
    eta (u_yy + u_zz) = -f on grids of n and 3n cells a side (the coarse cells' centres are fine cells' centres):
    the error falls by 9 (second order: measured order 1.999-2.000 at aspect 1, 2, 0.5), the Richardson
    extrapolation (9 u_3n - u_n) / 8 is the series to 1.4e-4 u_c (5e-5 at aspect 1; what is left is the corners'
    higher-order error), and the extrapolated mean of the solve is the series' mean (the flow rate) to 6e-5."""
    H = 2.0
    d = Domain.duct(H, aspect)
    uc = d.centre_shape()
    n = 16
    yc, zc, coarse = fd_poisson(H, aspect * H, n, int(round(aspect * n)))
    yf, zf, fine = fd_poisson(H, aspect * H, 3 * n, 3 * int(round(aspect * n)))
    on_coarse = fine[1::3, 1::3]
    assert np.allclose(yf[1::3], yc) and np.allclose(zf[1::3], zc)
    Y, Z = np.meshgrid(yc, zc, indexing="ij")
    exact = d.shape(Y, Z)
    e_coarse, e_fine = (np.abs(u - exact).max() / uc for u in (coarse, on_coarse))
    order = math.log(e_coarse / e_fine) / math.log(3.0)
    assert 1.98 < order < 2.02, (e_coarse, e_fine, order)
    extrapolated = np.abs((9 * on_coarse - coarse) / 8 - exact).max() / uc
    assert extrapolated < 2e-4 and extrapolated < 0.1 * e_fine
    series_mean = d.mean_over_centre() * uc
    m_coarse, m_fine = coarse.mean(), fine.mean()
    assert abs((9 * m_fine - m_coarse) / 8 - series_mean) / series_mean < 1e-4


def test_the_series_solves_the_poisson_problem_and_its_symmetries():
    """Its Laplacian is -1 (by finite differences of the series inside the duct), it vanishes on the four walls,
    it is even in y and z, and the expansion along z (aspect < 1) is the one along y with the axes exchanged."""
    d = Domain.duct(2.0, 1.6)  # walls at y = +-1, z = +-1.6
    rng = np.random.default_rng(3)
    y, z = rng.uniform(-0.9, 0.9, 20), rng.uniform(-1.5, 1.5, 20)
    h = 1e-3
    lap = (d.shape(y + h, z) + d.shape(y - h, z) + d.shape(y, z + h) + d.shape(y, z - h) - 4 * d.shape(y, z)) / h**2
    assert np.allclose(lap, -1.0, atol=1e-5)  # the finite differences' own error: 1e-6
    s = np.linspace(-1, 1, 9)
    assert np.abs(d.shape(1.0, 1.6 * s)).max() < 1e-7 and np.abs(d.shape(s, 1.6)).max() < 1e-7
    assert np.allclose(d.shape(-y, z), d.shape(y, z), atol=1e-14) and np.allclose(d.shape(y, -z), d.shape(y, z),
                                                                                  atol=1e-14)
    # the mean (the flow rate's closed form) is the quadrature of the profile: Gauss-Legendre in y and z
    gy, wy = np.polynomial.legendre.leggauss(60)
    Y, Z = np.meshgrid(gy, 1.6 * gy, indexing="ij")
    quad = (wy[:, None] * wy[None, :] * d.shape(Y, Z)).sum() / 4.0
    assert quad == pytest.approx(d.mean_over_centre() * d.centre_shape(), rel=1e-11)
    tall = Domain.duct(3.2, 2.0 / 3.2)  # the same duct turned by 90 degrees: height 3.2, width 2
    assert np.allclose(tall.shape(z, y), d.shape(y, z), rtol=1e-12, atol=1e-14)
    assert tall.centre_shape() == pytest.approx(d.centre_shape(), rel=1e-12)
    # the square duct: u_c = 0.2947 f a^2 / eta for the half-side a (White, Viscous Fluid Flow), mean/u_c 0.4770
    sq = Domain.duct(2.0, 1.0)
    assert sq.centre_shape() == pytest.approx(0.29469, abs=1e-5)
    assert sq.mean_over_centre() == pytest.approx(0.4770, abs=1e-4)


def test_the_slit_limit_of_the_series():
    """As the aspect grows the duct's centre-line velocity tends to the slit's f w^2 / 2 eta with the deficit of
    the series' first end-wall mode, (64 / pi^3) exp(-pi aspect / 2), its mid-plane profile to the parabola, and
    its mean/centre ratio to 2/3 as 1 - 0.630/aspect (the side walls' layers, a fixed fraction of the width)."""
    slit = Domain.slit(2.0)
    y = np.linspace(-1, 1, 11)
    for aspect in (4.0, 8.0, 16.0):
        d = Domain.duct(2.0, aspect)
        deficit = 1.0 - d.centre_shape() / slit.centre_shape()
        assert deficit == pytest.approx(64 / math.pi**3 * math.exp(-math.pi * aspect / 2), rel=2e-3)
        assert np.abs(d.shape(y, 0.0) - slit.shape(y)).max() <= 1.01 * deficit * slit.centre_shape()
        # the mean over the slit's: 1 - 0.630/aspect up to the exponentially small deficits
        mean = d.mean_over_centre() * d.centre_shape() / (slit.mean_over_centre() * slit.centre_shape())
        assert mean == pytest.approx(1 - 0.63021 / aspect, abs=2e-5)
    assert Domain.duct(2.0, 1e3).centre_shape() == pytest.approx(slit.centre_shape(), rel=1e-15)
    assert Domain.duct(2.0, 1e3).mean_over_centre() == pytest.approx(2 / 3 * (1 - 0.63021 / 1e3), rel=1e-7)


def test_confinement_and_capillary_number_use_the_height():
    """chi = d0 / H and C1 = 2 |u_c| r0 t_R / w^2 with w = H / 2 in the duct as in the slit (decision 49): the
    definitions of softprop.analysis.observables on the half-height."""
    from softprop.analysis.observables import capillary_number, confinement

    for d in (Domain.slit(24.0, 48.0, 48.0), Domain.duct(24.0, 2.0, 48.0), Domain.duct(24.0, 0.5, 48.0)):
        assert d.confinement(9.0) == pytest.approx(confinement(4.5, 12.0), rel=1e-15)
        assert d.capillary_number(1.6e-3, 4.5, 1150.0) == pytest.approx(capillary_number(1.6e-3, 4.5, 1150.0, 12.0),
                                                                        rel=1e-15)
    assert Domain.duct(24.0, 0.5).confinements(9.0) == (0.375, 0.75)
    assert Domain.slit(24.0).confinements(9.0) == (0.375, 0.0)


def test_domain_factory_and_bad_input():
    assert make_domain("slit", 10.0, 20.0, 30.0).boundaries == ("periodic", "wall", "periodic")
    assert make_domain("duct", 10.0, 20.0, aspect=2.0).lengths == (20.0, 10.0, 20.0)
    assert make_domain("duct", 10.0, aspect=2.0).kind == "duct" and Domain.slit(1.0).aspect == math.inf
    assert Domain.slit(1.0).boundaries == ("unbounded", "wall", "unbounded")
    with pytest.raises(ParameterError, match="^aspect: is the duct's"):
        make_domain("slit", 10.0, aspect=2.0)
    with pytest.raises(ParameterError, match="^aspect: is needed"):
        make_domain("duct", 10.0)
    with pytest.raises(ParameterError, match="^aspect: must be"):
        make_domain("duct", 10.0, aspect=-1.0)
    with pytest.raises(ParameterError, match="^domain: must be one of slit, duct"):
        make_domain("pipe", 10.0)
    with pytest.raises(ParameterError, match="x is the flow direction"):
        Domain((10.0, 10.0, 10.0), ("wall", "wall", "periodic"))
    with pytest.raises(ParameterError, match="inf exactly where"):
        Domain((math.inf, 10.0, 10.0), ("periodic", "wall", "periodic"))


# -- the lattice -------------------------------------------------------------------------------------------------


def _steady(ny: int, Sz: int, walls: str = "yz", start=True):
    """The steady lattice flow of a 1 x ny x Sz channel under the body force of centre-line velocity U_C: the
    profile (ny, Sz), the channel and its domain. Started from the series (the unique steady state is reached in a
    few viscous times), stopped when 100 steps change no node by more than 1e-12 U_C."""
    from softprop.lbm.channel import Channel, ChannelConfig

    cfg = ChannelConfig(Sx=1, ny=ny, Sz=Sz, tau=TAU, collision="trt", walls=walls)
    ch, d = Channel(cfg), cfg.domain
    f = d.body_force(U_C, cfg.eta)
    if start:
        Y, Z = np.meshgrid(ch.y, ch.z, indexing="ij")
        ch.set_velocity_profile(d.velocity(Y, Z, f, cfg.eta) if walls == "yz" else d.velocity(ch.y, 0.0, f, cfg.eta))
    ch.set_body_force(f)
    prev = None
    for _ in range(500):
        ch.step(100)
        u = ch.velocity[0, :, :, 0].copy()
        if prev is not None and np.abs(u - prev).max() < 1e-12 * U_C:
            return u, ch, d, f
        prev = u
    raise AssertionError("the duct did not reach its steady state")


def _error(ny: int, aspect: float) -> float:
    u, ch, d, f = _steady(ny, int(round(aspect * ny)))
    Y, Z = np.meshgrid(ch.y, ch.z, indexing="ij")
    return float(np.abs(u - d.velocity(Y, Z, f, ch.cfg.eta)).max() / U_C)


@pytest.mark.parametrize("aspect, bound", [(1.0, 5e-4), (2.0, 3.5e-4)])
def test_the_empty_duct_is_the_series_solution(aspect, bound):
    """Halfway bounce-back on the four walls, ny = 24: the steady profile is the series to < 1e-3 of the
    centre-line velocity everywhere (measured 4.0e-4 at aspect 1, 2.6e-4 at aspect 2; docs/lbm.md)."""
    assert _error(24, aspect) < bound


def test_the_duct_converges_at_second_order():
    """The lattice duct's error against the series falls by 4 from ny = 12 to 24 at aspect 2 (halfway bounce-back
    with the wall halfway between nodes is second order; measured 1.04e-3 -> 2.60e-4)."""
    e12, e24 = _error(12, 2.0), _error(24, 2.0)
    assert 3.6 < e12 / e24 < 4.4, (e12, e24)


def test_the_z_walls_are_the_y_walls():
    """The duct of 24 x 12 nodes (aspect 1/2) is the duct of 12 x 24 (aspect 2) turned by 90 degrees, to round-off:
    the side walls are the same halfway bounce-back as the y walls (D3Q19 is symmetric under y <-> z)."""
    wide, *_ = _steady(12, 24)
    tall, *_ = _steady(24, 12)
    assert np.abs(tall - wide.T).max() < 1e-12 * U_C


def test_a_wide_duct_has_the_slit_profile_on_its_mid_plane():
    """At aspect 8 the duct's mid-plane profile (the two node columns either side of z = 0) is the plane
    Poiseuille profile of the same body force to the series' end-wall deficit (7.2e-6 u_c), while near its side
    walls the flow is the duct's: zero at the walls, not the slit's parabola."""
    ny = 12
    u, ch, d, f = _steady(ny, 8 * ny)
    slit = Domain.slit(float(ny))
    parabola = slit.velocity(ch.y, 0.0, f, ch.cfg.eta)
    mid = u[:, 4 * ny - 1:4 * ny + 1].mean(axis=1)
    deficit = 1 - d.centre_shape() / slit.centre_shape()
    assert deficit < 1e-5
    assert np.abs(mid - parabola).max() / U_C < 2.5 * deficit + 2e-6
    # the outermost z columns sit half a spacing from the walls: a fraction of the parabola there
    assert u[:, 0].max() < 0.3 * parabola.max() and u[:, -1].max() < 0.3 * parabola.max()


def test_the_pi_drive_tracks_the_ducts_mean():
    """Drive('pi') in a duct from rest: the mean velocity settles at the duct's mean/centre ratio times u~ (the
    error falls ~15x per 2000 steps: 2e-7 after 10000), with a force within the lattice's 1e-3 of the series' (0.11%
    below it); Drive('force') applies the series' force per centre-line velocity."""
    from softprop.lbm.channel import Channel, ChannelConfig
    from softprop.lbm.drive import Drive

    cfg = ChannelConfig(Sx=1, ny=24, Sz=48, tau=TAU, collision="trt", walls="yz")
    ch, d = Channel(cfg), cfg.domain
    assert Drive("force").force(ch, U_C) == pytest.approx(cfg.eta * U_C / d.centre_shape(), rel=1e-15)
    drive = Drive("pi")
    for _ in range(10000):
        ch.body_force = drive.force(ch, U_C)
        ch.step(1)
    mean = float(ch.velocity[..., 0].mean())
    assert mean == pytest.approx(d.mean_over_centre() * U_C, rel=1e-6)
    assert ch.body_force == pytest.approx(d.body_force(U_C, cfg.eta), rel=2e-3)


def test_the_immersed_boundary_is_cut_by_the_ducts_side_walls():
    """In a duct (nz given) z is measured from the centre line and not wrapped: a node near the wall at z = +nz/2
    puts nothing into the first z layers (the slit wraps it there) and loses the weights beyond the wall, a
    field linear in z is interpolated exactly inside, and spreading and interpolation stay adjoint."""
    from softprop.lbm.ibm import ImmersedBoundary

    Sx, ny, nz = 8, 10, 12
    F = np.ascontiguousarray(np.array([[1.0], [0.0], [0.0]]))
    duct, slit = ImmersedBoundary(ny, nz=nz), ImmersedBoundary(ny)
    near = np.ascontiguousarray(np.array([[4.0], [0.0], [nz / 2 - 0.4]]))
    field = np.zeros((Sx, ny, nz, 3))
    duct.spread(F, near, field)
    assert field[:, :, :2, 0].sum() == 0.0 and 0.5 < field[..., 0].sum() < 1.0
    wrapped = np.zeros_like(field)
    slit.spread(F, np.ascontiguousarray(near + np.array([[0.0], [0.0], [0.5 * (nz - 1)]])), wrapped)
    assert wrapped[:, :, 0, 0].sum() > 0 and wrapped[..., 0].sum() == pytest.approx(1.0)
    # the duct's node k sits at z_k = k - (nz - 1)/2, the slit's at k: the same supports away from the walls
    rng = np.random.default_rng(1)
    X = np.ascontiguousarray(np.vstack([rng.uniform(0, Sx, 30), rng.uniform(-2, 2, 30), rng.uniform(-3, 3, 30)]))
    z = np.arange(nz) - 0.5 * (nz - 1)
    u = np.zeros((Sx, ny, nz, 3))
    u[..., 2] = 0.1 + 0.02 * z[None, None, :]
    assert np.allclose(duct.interpolate(u, X)[2], 0.1 + 0.02 * X[2], atol=1e-12)
    G = np.ascontiguousarray(rng.normal(size=(3, 30)))
    f2 = np.zeros((Sx, ny, nz, 3))
    X[2] = rng.uniform(-nz / 2 + 0.1, nz / 2 - 0.1, 30)
    duct.spread(G, X, f2)
    v = rng.normal(size=f2.shape)
    assert (G * duct.interpolate(v, X)).sum() == pytest.approx((f2 * v).sum(), rel=1e-10)
    with pytest.raises(ValueError, match="duct 12 nodes wide"):
        duct.support(X, (Sx, ny, nz + 1, 3))
    with pytest.raises(ParameterError, match="^nz"):
        ImmersedBoundary(ny, nz=0)


# -- the config and the run --------------------------------------------------------------------------------------

TINY = dict(preset="quick", Sx=24, ny=16, r0=3.0, subdivisions=1, T1=100, periods=1, A=4.0, u1=4e-3, tilt=10.0,
            samples_per_period=50)


def test_the_domain_keys_leave_every_slit_hash_unchanged():
    """At the slit (the default) neither key is in a run's parameters; a duct's are, its width Sz = aspect * ny,
    and its parameters resolve back to the same run."""
    from softprop.config import DUCT_DOMAINS, RbcLbmConfig
    from softprop.config import resolve_rbc_lbm as resolve

    assert DUCT_DOMAINS == DOMAINS
    base = resolve(dict(TINY, Sz=24))
    assert base.as_dict() == resolve(dict(TINY, Sz=24, domain="slit")).as_dict()
    assert not {"domain", "aspect"} & set(base.as_dict())
    cfg = resolve(dict(TINY, domain="duct", aspect=2.0))
    d = cfg.as_dict()
    assert (d["domain"], d["aspect"], d["Sz"]) == ("duct", 2.0, 32)
    assert resolve(d).as_dict() == d
    assert cfg.start_origin() == (12.0, 0.0, 0.0)  # z from the duct's centre line
    assert cfg.make_domain() == Domain.duct(16.0, 2.0, 24.0)
    assert RbcLbmConfig().make_domain() == Domain.slit(47.0, 128.0, 128.0)


@pytest.mark.parametrize("values, key, text", [
    (dict(aspect=2.0), "aspect", "set domain=duct"),
    (dict(domain="duct"), "aspect", "is needed with domain=duct"),
    (dict(domain="duct", aspect=2.0, engine="slit"), "domain", "engine=slit is periodic in z"),
    (dict(domain="duct", aspect=1.1), "aspect", "whole number of nodes"),
    (dict(domain="duct", aspect=2.0, Sz=30), "Sz", "the duct's width"),
    (dict(domain="duct", aspect=2.0, backend="gpu"), "domain", "backend=cpu"),
    (dict(domain="duct", aspect=2.0, start="periodic"), "start", "a duct starts at rest"),
    (dict(domain="duct", aspect=1.0, z0=6.0), "z0", "inside the duct"),
    (dict(domain="duct", aspect=0.0), "aspect", "must be in"),
])
def test_bad_duct_input_is_one_line_naming_the_key(values, key, text):
    from softprop.config import resolve_rbc_lbm as resolve

    with pytest.raises(ParameterError) as e:
        resolve({**TINY, **values})
    assert e.value.name == key and text in str(e.value) and "\n" not in str(e.value)


def test_an_rbc_in_the_duct_stays_finite_and_inside():
    """``softprop run rbc --set engine=lbm --set domain=duct --set aspect=2`` at a tiny resolution (24 x 16 x 32,
    r0 = 3, 42 nodes, 500 steps), started off the centre line in z and tilted: the run finishes, its summary is
    finite, the membrane keeps its volume (measured 5e-5), every node stays inside the four walls and the cell
    keeps its place across the duct (z0 = 5 to 1e-4 in 500 steps: no wrap, no push through the side wall)."""
    from softprop.api import run

    res = run("rbc", dict(TINY, engine="lbm", domain="duct", aspect=2.0, z0=5.0))
    s, x = res.summary, res.state.x
    assert s["steps"] == 500 and (s["params"]["domain"], s["params"]["Sz"]) == ("duct", 32)
    assert all(math.isfinite(v) for v in (s["dx_over_d0"], s["volume_change"], s["chi"], s["C1"]))
    assert abs(s["volume_change"]) < 1e-3
    assert np.abs(x[1]).max() < 8.0 - 0.5 and np.abs(x[2]).max() < 16.0 - 0.5
    assert np.abs(x[2].mean() - 5.0) < 0.05
    assert s["chi"] == pytest.approx(6.0 / 16.0)


def test_the_slit_engine_refuses_a_duct_on_the_command_line():
    """``softprop run rbc --set engine=slit --set domain=duct --set aspect=2``: exit status 2 and one line naming
    the key."""
    import subprocess
    import sys

    p = subprocess.run([sys.executable, "-m", "softprop", "run", "rbc", "--set", "engine=slit", "--set",
                        "domain=duct", "--set", "aspect=2"], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("softprop: error: domain: duct needs engine=lbm"), p.stderr


def test_a_duct_run_extended_is_the_uninterrupted_run(tmp_path):
    """The duct's fluid state (PDFs with the z walls' ghost layers, the AA parity) is all in the checkpoint: one
    period, then extended to two from its folder, is the two-period run bit for bit. The period has an odd number
    of steps (305), so the checkpoint falls where the in-place pattern keeps PDFs in the ghost layers."""
    from softprop.api import run

    duct = dict(TINY, engine="lbm", domain="duct", aspect=2.0, z0=2.0, T1=61)
    whole = run("rbc", dict(duct, periods=2))
    run("rbc", dict(duct, periods=1), out_dir=tmp_path / "run")
    extended = run("rbc", dict(duct, periods=2), out_dir=tmp_path / "run", extend=True)
    assert np.array_equal(extended.state.x, whole.state.x)
    assert extended.summary["dx"] == whole.summary["dx"]
