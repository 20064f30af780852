"""The free-space boundary-integral core (hydro/bim.py, docs/bim.md) against exact Stokes solutions on spheres.

Measured (icosphere, radius a; errors are max over the nodes, relative): translation 1.64e-2 / 4.07e-3 / 1.00e-3
at 162 / 642 / 2562 nodes (order 2.01, 2.02); rotation 2.56e-2 / 6.44e-3 / 1.63e-3; strain (stresslet)
3.60e-2 / 9.14e-3 / 2.35e-3; GMRES drag 5.4e-3 / 1.4e-3 / 3.5e-4; volume rate of a smooth density
4.8e-4 / 6.2e-5 / 7.8e-6 at a = 1 (order 3). The error is the flat-triangle geometry's: the quadrature alone
(against a much finer rule on the same flat mesh) is 2.6e-7 / 6.8e-8 / 4.7e-8 (docs/bim.md).
"""
from math import factorial

import numpy as np
import pytest

from softprop.hydro.bim import (SingleLayer, duffy_rule, nodal_areas, nodal_normals, refined_rule,
                                single_layer_numpy, solve_density, sphere_mesh, triangle_rule,
                                volume_gradient)

STRAIN = np.array([[0.3, 0.5, 0.1], [0.5, -0.1, 0.2], [0.1, 0.2, -0.2]])  # symmetric, traceless


def _order(errors):
    return [float(np.log2(errors[i] / errors[i + 1])) for i in range(len(errors) - 1)]


@pytest.mark.parametrize("points, degree", [(1, 1), (3, 2), (6, 4), (7, 5)])
def test_dunavant_rules_are_exact_to_their_degree(points, degree):
    b, w = triangle_rule(points)
    assert w.sum() == pytest.approx(1.0, abs=1e-14)
    for i in range(degree + 2):
        for j in range(degree + 2 - i):
            exact = 2 * factorial(i) * factorial(j) / factorial(i + j + 2)  # mean of l1^i l2^j on the triangle
            got = (w * b[:, 1] ** i * b[:, 2] ** j).sum()
            if i + j <= degree:
                assert got == pytest.approx(exact, abs=1e-14), (i, j)
    rb, rw = refined_rule(points, 2)
    assert rb.shape == (16 * points, 3) and rw.sum() == pytest.approx(1.0, abs=1e-14)


def _inv_r_exact(p0, p1, p2):
    """\\int_T dS / |y - p0| over the triangle (p0, p1, p2), p0 a vertex: polar coordinates about p0."""
    t = (p2 - p1) / np.linalg.norm(p2 - p1)
    foot = p1 + np.dot(p0 - p1, t) * t
    h = np.linalg.norm(foot - p0)
    return h * (np.arcsinh(np.dot(p2 - foot, t) / h) - np.arcsinh(np.dot(p1 - foot, t) / h))


def test_duffy_rule_integrates_the_vertex_singularity_spectrally():
    p = np.array([[0.1, 0.2, 0.0], [1.3, 0.1, 0.2], [0.2, 0.9, -0.1]])
    A = 0.5 * np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0]))
    exact = _inv_r_exact(*p)
    errs = []
    for nv in (2, 4, 12):
        b, w = duffy_rule(2, nv)
        errs.append(abs(A * (w / np.linalg.norm(b @ p - p[0], axis=1)).sum() / exact - 1))
    assert errs[0] > errs[1] > errs[2] and errs[2] < 1e-8, errs  # measured 3.3e-3, 4.9e-4, 3.3e-10


def test_numba_kernel_equals_the_numpy_version():
    """The numba kernels (near faces from a cell list) against numpy's brute-force pairs: a rough sphere, and the
    biconcave shape, whose dimple brings faces of the other side near (its thickness at the centre is ~0.2 r0)."""
    from softprop.models.particles.mesh import biconcave

    rng = np.random.default_rng(1)
    x, f = sphere_mesh(2, 1.3)
    rough = x * (1 + 0.05 * rng.standard_normal(x.shape[1]))
    v, f3 = sphere_mesh(3)
    for pts, faces, factor in ((rough, f, 2.0), (biconcave(v, 1.0), f3, 4.0)):
        dens = rng.standard_normal(pts.shape)
        op = SingleLayer(faces, mu=0.7, near_factor=factor)
        u = op(pts, dens)
        assert np.abs(u - single_layer_numpy(op, pts, dens, chunk=50)).max() < 1e-12 * np.abs(u).max()
    with pytest.raises(Exception, match="near_factor"):
        SingleLayer(f, near_factor=0.5)


def test_single_layer_is_linear_and_rotation_equivariant():
    x, f = sphere_mesh(2)
    rng = np.random.default_rng(2)
    x = x * (1 + 0.1 * x[0] ** 2)
    f1, f2 = rng.standard_normal(x.shape), rng.standard_normal(x.shape)
    op = SingleLayer(f, mu=2.0)
    assert np.allclose(op(x, 2 * f1 - f2), 2 * op(x, f1) - op(x, f2), atol=1e-12)
    Q, _ = np.linalg.qr(rng.standard_normal((3, 3)))
    shift = np.array([[3.0], [-1.0], [0.5]])
    assert np.allclose(op(Q @ x + shift, Q @ f1), Q @ op(x, f1), atol=1e-12)
    assert np.allclose(op(x, f1) * 2.0, SingleLayer(f, mu=1.0)(x, f1), atol=1e-12)  # 1/mu


def test_translating_sphere_second_order():
    """f = 3 mu U / (2a) (the force per area on the fluid; the fluid's traction on the sphere is its negative)
    has the single layer U on the sphere: the drag 6 pi mu a U (Pozrikidis 1992)."""
    a, mu, U = 1.7, 0.8, np.array([1.0, 0.3, -0.2])
    errs = []
    for s in (2, 3):
        x, f = sphere_mesh(s, a)
        dens = np.repeat((3 * mu / (2 * a) * U)[:, None], x.shape[1], 1)
        assert (dens * nodal_areas(x, f)).sum(1) == pytest.approx(6 * np.pi * mu * a * U, rel=0.03)
        u = SingleLayer(f, mu=mu)(x, dens)
        errs.append(np.abs(u - U[:, None]).max() / np.linalg.norm(U))
    assert errs[0] == pytest.approx(1.64e-2, rel=0.05) and errs[1] == pytest.approx(4.07e-3, rel=0.05), errs
    assert 1.9 < _order(errs)[0] < 2.1


def test_rotating_sphere_and_sphere_in_strain():
    """Rotation Omega: f = 3 mu Omega x n gives u = Omega x x (torque 8 pi mu a^3 Omega). A torque-free sphere in
    the linear flow E.x + w x x: f = 5 mu E.n (the stresslet 20/3 pi mu a^3 E, Batchelor 1970) gives the
    disturbance -E.x on the sphere, i.e. SL[5 mu E.n] = E.x."""
    a, mu, Om = 0.9, 1.3, np.array([0.2, 1.0, 0.5])
    er, es = [], []
    for s in (2, 3):
        x, f = sphere_mesh(s, a)
        n = nodal_normals(x, f)
        op = SingleLayer(f, mu=mu)
        fr = 3 * mu * np.cross(Om[:, None], n, axis=0)
        torque = (np.cross(x, fr, axis=0) * nodal_areas(x, f)).sum(1)
        assert torque == pytest.approx(8 * np.pi * mu * a**3 * Om, rel=0.03)
        target = np.cross(Om[:, None], x, axis=0)
        er.append(np.abs(op(x, fr) - target).max() / np.abs(target).max())
        es.append(np.abs(op(x, 5 * mu * STRAIN @ n) - STRAIN @ x).max() / np.abs(STRAIN @ x).max())
    assert er[1] < 8e-3 and es[1] < 1e-2, (er, es)
    assert 1.9 < _order(er)[0] < 2.1 and 1.9 < _order(es)[0] < 2.1, (er, es)


def test_gmres_drag_of_a_translating_sphere():
    """The inverse problem: the density with SL[f] = U on the sphere by GMRES; drag sum_a A_a f_a vs 6 pi mu a U."""
    a, mu, U = 1.0, 1.0, np.array([0.2, -1.0, 0.4])
    errs = []
    for s in (2, 3):
        x, f = sphere_mesh(s, a)
        op = SingleLayer(f, mu=mu)
        dens, info = solve_density(op, x, np.repeat(U[:, None], x.shape[1], 1), rtol=1e-9)
        assert info["converged"] and info["iterations"] < 40, info
        drag = (dens * nodal_areas(x, f)).sum(1)
        errs.append(np.linalg.norm(drag - 6 * np.pi * mu * a * U) / np.linalg.norm(6 * np.pi * mu * a * U))
        # the solution is the uniform density up to the discretisation
        assert np.abs(dens - 1.5 * mu / a * U[:, None]).max() < 0.1 * 1.5 * np.linalg.norm(U)
    assert errs[0] == pytest.approx(5.4e-3, rel=0.1) and errs[1] == pytest.approx(1.4e-3, rel=0.1), errs
    assert 1.9 < _order(errs)[0] < 2.1


def test_single_layer_conserves_volume_to_third_order():
    """div u = 0 for any density, so the mesh volume rate sum_a u_a . dV/dx_a vanishes with the mesh: measured
    relative to \\int |u| dS, 3.5e-4 / 4.5e-5 (order 2.95); and the normal density has no flow (\\int G.n = 0)."""
    rng = np.random.default_rng(0)
    C = rng.normal(size=(3, 10))
    rel, null = [], []
    for s in (2, 3):
        x, f = sphere_mesh(s, 2.0)
        basis = np.vstack([np.ones(x.shape[1]), x, x**2, x[0] * x[1], x[1] * x[2], x[0] * x[2]])
        op = SingleLayer(f)
        u = op(x, C @ basis)
        rel.append(abs((u * volume_gradient(x, f)).sum()) / (np.linalg.norm(u, axis=0) * nodal_areas(x, f)).sum())
        n = nodal_normals(x, f)
        null.append(np.abs(op(x, n)).max() / np.abs(op(x, np.roll(n, 1, axis=0))).max())
    assert rel[1] < 1e-4 and _order(rel)[0] > 2.7, rel
    assert null[1] < 1e-2 and null[1] < null[0] / 3, null


def test_capsule_in_shear_short():
    """Neo-Hookean capsule (162 nodes, bending and volume penalty off) in unbounded shear at Ca = 0.2 (E_s = 3 G_s
    convention of the table), viscosity ratio 1, Heun: D at strain 4 against Ramanujan & Pozrikidis' 0.50
    (measured 0.527, +5.4%; the 162-node Stokesian bead capsule gives 0.503); its own volume change 1.1%."""
    from softprop.apps.experiments.validation import capsule_shear_bim, load_reference

    Ca = 0.2
    r = capsule_shear_bim(Ca=Ca, subdivisions=2, strain=4.0)  # dt = 0.5 b mu / kS (stable to 1.6, not 3.2)
    D, ang_deg = r["D"], r["angle_deg"]
    ref = load_reference("capsule_shear_taylor_deformation.csv")
    Dref = float(ref["D_approx"][np.isclose(ref["Ca"], Ca)][0])
    assert D == pytest.approx(Dref, rel=0.1)
    assert 15 < ang_deg < 25
    assert abs(r["volume_change"]) < 0.02
