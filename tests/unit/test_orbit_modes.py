"""The modes of an orbit's multipliers (apps/orbit.ritz_multipliers' Ritz vectors, mode_content; docs/orbit.md
"The modes of the bim orbit's multipliers"): the vectors of a linear map with known multipliers are its
eigenvectors, and a mode's content in rigid motions and mirror parity is read off exactly for rigid fields."""
from __future__ import annotations

import numpy as np
import pytest

from softprop.apps.orbit import Shooting, mode_content, ritz_multipliers

from .test_orbit_newton_picard import LinearMap


@pytest.fixture(scope="module")
def cell():
    """The RBC's rest mesh (162 nodes): mirror-symmetric in y and z through its centroid."""
    from softprop.config import resolve_rbc_lbm

    cfg = resolve_rbc_lbm({"preset": "half", "engine": "bim", "subdivisions": 2})
    p = cfg.make_particle()
    return np.ascontiguousarray(p.instance()), p.d0, p.faces


def test_ritz_vectors_are_the_maps_eigenvectors():
    """On the synthetic map (multipliers 1.02, 0.995, 0.97, a pair, 0.8, the rest +-0.2), 30 products: each real
    leading Ritz vector v satisfies M v = theta v to 1e-8 and lies in the dominant eigenspace's span."""
    pm = LinearMap()
    sh = Shooting(pm, pm.x_star, 1e-6, None)
    y = pm(pm.x_star)
    theta, bounds, used, V = ritz_multipliers(sh, pm.x_star.ravel(), y, 3, 30)
    assert V.shape == (pm.x_star.size, 3) and used == 30
    assert np.allclose(theta.real, [1.02, 0.995, 0.97], atol=1e-8)
    for i in range(3):
        v = V[:, i].real / np.linalg.norm(V[:, i].real)
        assert np.linalg.norm(pm.B @ v - theta[i].real * v) < 1e-6
        assert np.linalg.norm(pm.U_dom @ (pm.U_dom.T @ v) - v) < 1e-6


def test_mode_content_reads_rigid_motions_and_parity(cell):
    """A rotation about z (the vorticity axis of the channel flow: a tilt in the x-y plane) is all rotation[2];
    a y translation (a lateral offset across the gap) all translation[1]; both are antisymmetric under the mirror
    y -> -y and symmetric under z -> -z. A field orthogonal to the six rigid ones is all deformation, and a
    complex mode counts its two parts together. A rigid motion has no share along the volume's gradient, a uniform
    expansion a large one."""
    x, d0, faces = cell
    r = x - x.mean(axis=1, keepdims=True)
    rot_z = np.cross([0.0, 0.0, 1.0], r.T).T
    m = mode_content(x, rot_z, d0, faces)
    assert m["volume"] == pytest.approx(0.0, abs=1e-12)  # a rigid motion keeps the volume
    assert m["rotation"][2] == pytest.approx(1.0) and m["deformation"] == pytest.approx(0.0, abs=1e-12)
    assert m["antisymmetric_y"] == pytest.approx(1.0) and m["antisymmetric_z"] == pytest.approx(0.0, abs=1e-12)
    ty = np.zeros_like(x)
    ty[1] = 1.0
    m = mode_content(x, ty, d0)
    assert m["translation"] == pytest.approx([0.0, 1.0, 0.0], abs=1e-12)
    assert m["antisymmetric_y"] == pytest.approx(1.0) and m["antisymmetric_z"] == pytest.approx(0.0, abs=1e-12)
    # a squeeze along y (symmetric in both mirrors, no rigid part)
    sq = np.zeros_like(x)
    sq[1] = r[1]
    sq[0] = -r[0]
    m = mode_content(x, sq, d0)
    assert m["deformation"] == pytest.approx(1.0) and sum(m["rotation"]) == pytest.approx(0.0, abs=1e-12)
    assert m["antisymmetric_y"] == pytest.approx(0.0, abs=1e-12)
    # half rotation, half squeeze (equal norms), as the two parts of one complex mode
    z = rot_z / np.linalg.norm(rot_z) + 1j * sq / np.linalg.norm(sq)
    m = mode_content(x, z, d0)
    assert m["rotation"][2] == pytest.approx(0.5) and m["deformation"] == pytest.approx(0.5)
    assert m["antisymmetric_y"] == pytest.approx(0.5)
    # a uniform expansion changes the volume (and is deformation); without faces no volume share
    m = mode_content(x, r, d0, faces)
    assert m["deformation"] == pytest.approx(1.0) and m["volume"] > 0.5
    assert mode_content(x, r, d0)["volume"] is None
    # a state without the mirror has no parity
    bent = x.copy()
    bent[1] += 0.05 * r[0] ** 2 / d0
    assert mode_content(bent, ty, d0)["antisymmetric_y"] is None
