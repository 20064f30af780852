"""Membrane meshes and mechanics: topology checks, curvature operators, Meyer force, moduli."""
import math

import numpy as np
import pytest

from softprop.errors import ParameterError
from softprop.models.mechanics.membrane import (
    DihedralBending,
    InPlaneStrain,
    MeyerBending,
    remove_net_force_and_torque,
    VolumeConservation,
    curvatures,
    helfrich_energy,
)
from softprop.models.particles import capsule, red_blood_cell
from softprop.models.particles.mesh import MeshTopology, area, biconcave, icosphere, mean_edge_length, volume
from tests.conftest import central_gradient


def test_icosphere_counts_and_capsule_radius():
    v, f = icosphere(3)
    assert v.shape == (3, 642) and f.shape == (1280, 3)
    top = MeshTopology(f, 642)
    assert top.edges.shape == (1920, 2)
    assert np.allclose(np.linalg.norm(v, axis=0), 1.0)
    c = capsule(b=1.0)
    # the paper quotes r0 = 6.63 for b = 1
    assert c.r0 == pytest.approx(6.63, abs=0.01)
    assert mean_edge_length(c.reference, c.faces) == pytest.approx(1.0)
    assert volume(c.reference, c.faces) > 0  # outward orientation


def test_bad_meshes_are_refused():
    v, f = icosphere(1)
    with pytest.raises(ParameterError, match="not closed"):
        MeshTopology(f[1:], v.shape[1])
    with pytest.raises(ParameterError, match="non-manifold or inconsistently oriented"):
        MeshTopology(np.vstack([f, f[:1]]), v.shape[1])
    flipped = f.copy()
    flipped[0] = flipped[0, ::-1]
    with pytest.raises(ParameterError, match="mesh"):
        MeshTopology(flipped, v.shape[1])


def test_biconcave_shape():
    v, f = icosphere(3)
    x = biconcave(v, 9.0)
    assert x[1].max() == pytest.approx(9.0, rel=1e-3) and x[2].max() == pytest.approx(9.0, rel=1e-3)
    # Evans-Fung: centre thickness r0 * C0, maximum thickness ~ 0.66 r0
    assert 2 * x[0].max() == pytest.approx(0.656 * 9.0, rel=0.02)
    assert volume(x, f) > 0
    MeshTopology(f, x.shape[1])


@pytest.mark.parametrize("s", [2, 3, 4])
def test_sphere_mean_curvature_within_one_percent(s):
    v, f = icosphere(s)
    R = 2.5
    H, K, A, n = curvatures(np.ascontiguousarray(v * R), f)
    assert np.abs(H * R - 1).max() < 0.01
    assert np.allclose((n * v).sum(0), 1.0, atol=1e-3)  # normals point outwards
    assert A.sum() == pytest.approx(area(v * R, f), rel=1e-12)
    if s >= 3:
        assert abs(K.mean() * R * R - 1) < 0.01
    # Gauss-Bonnet holds exactly for the angle deficit
    assert (K * A).sum() == pytest.approx(4 * math.pi, rel=1e-12)


def _deformed(s=2, seed=0):
    v, f = icosphere(s)
    X = np.ascontiguousarray(4.0 * v)
    r = np.random.default_rng(seed)
    x = np.ascontiguousarray(X * np.array([[1.25], [0.9], [1.0]]) + 0.05 * r.normal(size=X.shape))
    return X, x, f


def membrane_terms(X, f):
    top = MeshTopology(f, X.shape[1])
    return [VolumeConservation(f, 3.0, volume(X, f)), InPlaneStrain(f, X, "neo_hookean", 0.2),
            InPlaneStrain(f, X, "skalak", 0.2, 20.0), DihedralBending(top.dihedral, 0.1)]


def test_exact_terms_force_is_minus_gradient():
    X, x, f = _deformed(1)
    for t in membrane_terms(X, f):
        F = t.forces(x)
        G = central_gradient(t.energy, x)
        assert np.abs(F - G).max() < 1e-6 * np.abs(G).max(), t.name
        assert abs(t.energy(X)) < 1e-12 or t.name == "dihedral_bending"


def test_membrane_forces_have_no_net_force_or_torque():
    X, x, f = _deformed(2, seed=3)
    for t in membrane_terms(X, f) + [MeyerBending(f, 0.1)]:
        F = t.forces(x)
        scale = np.abs(F).max()
        assert np.abs(F.sum(1)).max() < 1e-10 * scale, t.name
        assert np.abs(np.cross(x.T, F.T).sum(0)).max() < 1e-9 * scale * np.abs(x).max(), t.name


def test_rigid_body_projection_removes_exactly_a_rigid_force_field():
    rng = np.random.default_rng(7)
    x = rng.normal(size=(3, 50)) + np.array([[3.0], [-1.0], [2.0]])
    F = rng.normal(size=(3, 50))
    P = remove_net_force_and_torque(x, F.copy())
    r = x - x.mean(1, keepdims=True)
    scale = np.abs(F).max()
    assert np.abs(P.sum(1)).max() < 1e-12 * 50 * scale
    assert np.abs(np.cross(r.T, P.T).sum(0)).max() < 1e-11 * 50 * scale * np.abs(r).max()
    # what was removed is a rigid field m + w x r, and the projection is idempotent
    D = F - P
    m = D.mean(1, keepdims=True)
    w = np.linalg.lstsq(np.stack([np.cross(e, r.T).T.ravel() for e in np.eye(3)], 1), (D - m).ravel(), rcond=None)[0]
    assert np.abs(D - m - np.cross(w, r.T).T).max() < 1e-12 * scale
    assert np.abs(remove_net_force_and_torque(x, P.copy()) - P).max() < 1e-13 * scale


def test_meyer_force_approaches_helfrich_gradient_with_refinement():
    errs = []
    for s in (1, 2, 3):
        v, f = icosphere(s)
        x = np.ascontiguousarray(biconcave(v, 3.0))
        t = MeyerBending(f, 0.1)
        F = t.forces(x)
        G = central_gradient(lambda y: helfrich_energy(y, f, 0.1), x, h=1e-5)
        errs.append(np.linalg.norm(F - G) / np.linalg.norm(G))
    # measured: 0.29, 0.16, 0.058 (642 nodes)
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.1


def test_meyer_literal_sign_points_up_the_gradient():
    v, f = icosphere(2)
    x = np.ascontiguousarray(v * np.array([[3.0], [2.0], [1.5]]))
    G = central_gradient(lambda y: helfrich_energy(y, f, 0.1), x, h=1e-5)
    lit = MeyerBending(f, 0.1, literal=True).forces(x)
    ok = MeyerBending(f, 0.1).forces(x)
    cos = lambda a, b: (a * b).sum() / np.linalg.norm(a) / np.linalg.norm(b)  # noqa: E731
    assert cos(lit, G) < -0.9 and cos(ok, G) > 0.99


def test_meyer_force_vanishes_on_sphere():
    v, f = icosphere(3)
    F = MeyerBending(f, 0.1).forces(np.ascontiguousarray(3 * v))
    # H^2 - K and Laplacian of H vanish for a sphere up to discretisation: tiny compared with kB/R
    assert np.abs(F).max() < 1e-3 * 0.1 / 3


@pytest.mark.parametrize("law", ["neo_hookean", "skalak"])
def test_small_strain_moduli(law):
    # one flat triangle, small biaxial stretch e1, e2: W = mu (e1^2 + e2^2) + (K - mu)/2 (e1 + e2)^2
    X = np.ascontiguousarray(np.array([[0.0, 1.0, 0.2], [0.0, 0.0, 0.9], [0.0, 0.0, 0.0]]))
    t = InPlaneStrain(np.array([[0, 1, 2]]), X, law, kappa_S=0.3, kappa_alpha=7.0)
    mu, K = t.small_strain_moduli()
    A0 = t.A0[0]
    for e1, e2 in ((1e-4, 0.0), (1e-4, 1e-4), (1e-4, -1e-4)):
        x = np.ascontiguousarray(X * np.array([[1 + e1], [1 + e2], [1.0]]))
        W = t.energy(x) / A0
        expect = mu * (e1**2 + e2**2) + 0.5 * (K - mu) * (e1 + e2) ** 2
        assert W == pytest.approx(expect, rel=2e-3)


def test_neo_hookean_equibiaxial_closed_form():
    X = np.ascontiguousarray(np.array([[0.0, 1.0, 0.3], [0.0, 0.0, 0.8], [0.0, 0.0, 0.0]]))
    t = InPlaneStrain(np.array([[0, 1, 2]]), X, "neo_hookean", kappa_S=0.5)
    lam = 1.3
    W = t.energy(np.ascontiguousarray(lam * X)) / t.A0[0]
    assert W == pytest.approx(0.25 * (2 * lam**2 - 3 + lam**-4))


def test_rbc_rest_state_is_strain_and_volume_free_and_checks():
    r = red_blood_cell()
    x = r.instance()
    assert r.check(x) is None
    # the biconcave rest shape is the strain reference and has V = V0: only bending acts at rest
    scale = 0.0
    for t in r.terms:
        F = np.zeros_like(x)
        t.add_forces(x, F)
        if t.name in ("strain", "volume"):
            rest = np.abs(F).max()
            stretched = np.zeros_like(x)
            t.add_forces(np.ascontiguousarray(1.01 * x), stretched)
            assert rest <= 1e-9 * np.abs(stretched).max(), (t.name, rest)
        else:
            scale = max(scale, np.abs(F).max())
    assert np.allclose(r.forces(x), sum(_term_force(t, x) for t in r.terms if t.name not in ("strain", "volume")),
                       rtol=0, atol=1e-9 * scale)
    squeezed = np.ascontiguousarray(x * 0.9)
    assert "volume drift" in r.check(squeezed)
    inverted = x.copy()
    a, b, c = r.faces[0]
    inverted[:, b] = inverted[:, a]
    assert "inverted" in r.check(np.ascontiguousarray(inverted))


def test_cotangent_operators_match_libigl():
    igl = pytest.importorskip("igl")
    from softprop.models.mechanics.membrane import _meyer_geometry

    v, f = icosphere(2)
    x = np.ascontiguousarray(biconcave(v, 3.0))
    A, L, n, ang, cots = _meyer_geometry(x, f, x.shape[1])
    V = np.ascontiguousarray(x.T)
    F = np.ascontiguousarray(f.astype(np.int32))
    Lc = igl.cotmatrix(V, F)  # sum over j of (cot a + cot b)/2 (x_j - x_i)
    M = igl.massmatrix(V, F, igl.MASSMATRIX_TYPE_VORONOI)
    assert np.allclose(M.diagonal(), A, rtol=1e-10)
    ref = -(2 * Lc @ V).T / (2 * A)  # the supplement's sign: sum w (x_i - x_j) / (2A)
    assert np.allclose(L, ref, rtol=1e-8, atol=1e-10)


def _term_force(term, x):
    F = np.zeros_like(x)
    term.add_forces(x, F)
    return F


def test_outlines_of_a_sphere():
    """Mid-plane section and silhouette of a meshed sphere are circles of its radius (to the mesh's chord error)."""
    from softprop.analysis.shape import section_segments, silhouette_segments

    v, f = icosphere(3)
    R, c = 2.5, np.array([1.0, 2.0, -3.0])
    # a generic orientation: no vertex exactly on the cutting plane, no face seen exactly edge-on
    a, b = 0.3, 0.7
    rot = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]]) @ \
        np.array([[np.cos(b), 0, np.sin(b)], [0, 1, 0], [-np.sin(b), 0, np.cos(b)]])
    x = np.ascontiguousarray(R * (rot @ v) + c[:, None])
    for segs in (section_segments(x, f), silhouette_segments(x, f)):
        r = np.hypot(segs[..., 0] - c[0], segs[..., 1] - c[1])
        assert r.max() <= R * (1 + 1e-12) and r.min() > 0.99 * R
        length = np.linalg.norm(segs[:, 1] - segs[:, 0], axis=1).sum()
        assert length == pytest.approx(2 * np.pi * R, rel=5e-3)
        # a closed curve: every end point is shared by exactly two segments
        ends = np.round(segs.reshape(-1, 2), 9)
        _, counts = np.unique(ends, axis=0, return_counts=True)
        assert np.all(counts == 2)


def test_shape_change_speed_ignores_tank_treading():
    """Nodes sliding along a steady surface do not change the shape; an inflation does, at its radial speed."""
    from softprop.analysis.shape import shape_change_speed

    v, f = icosphere(3)
    R = 3.0
    x = np.ascontiguousarray(R * v + np.array([[5.0], [1.0], [2.0]]))
    r = x - x.mean(axis=1, keepdims=True)
    spin = np.cross(np.array([0.0, 0.0, 0.7])[:, None], r, axis=0) + np.array([[0.2], [0.0], [0.0]])
    rel = np.abs(spin - spin.mean(axis=1, keepdims=True)).max()  # large relative node speeds ...
    # ... that do not change the shape: what remains is the mesh normals' error (~1 degree on 642 nodes)
    assert shape_change_speed(x, spin, f) < 0.03 * rel
    grow = 0.05 * r / R
    assert shape_change_speed(x, grow, f) == pytest.approx(0.05, rel=1e-3)
