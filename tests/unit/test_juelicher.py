"""Jülicher's variational Helfrich bending (issue 38 item 2): exact gradient, invariances, convergence against the
continuum (sphere and the Evans-Fung RBC), its known pointwise limitation, the ``bending`` key and a short run."""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from benchmarks.bending_accuracy import DOC, OUT, continuum_energy, continuum_work, docs_block, smooth_field
from softprop.config import RunConfig, resolve_rbc_lbm
from softprop.config.schema import BENDINGS, RbcLbmConfig, RbcStokesConfig
from softprop.errors import ParameterError
from softprop.models.mechanics.membrane import JuelicherBending, MeyerBending, helfrich_energy, juelicher_curvature
from softprop.models.particles import rbc as rbc_module
from softprop.models.particles.mesh import MeshTopology, biconcave, icosphere
from softprop.models.particles.rbc import RBC_SHAPE, red_blood_cell
from tests.conftest import central_gradient


def _mesh(s):
    v, f = icosphere(s)
    return v, f, MeshTopology(f, v.shape[1]).dihedral


def _rotation(rng):
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


@pytest.mark.parametrize("area", ["barycentric", "mixed"])
@pytest.mark.parametrize("shape", ["perturbed_sphere", "rbc"])
def test_force_is_minus_gradient(shape, area):
    rng = np.random.default_rng(4)
    if shape == "rbc":
        v, f, q = _mesh(3)
        x = np.ascontiguousarray(biconcave(v, 9.0, **RBC_SHAPE))
    else:
        v, f, q = _mesh(2)
        x = np.ascontiguousarray(3.0 * v * np.array([[1.2], [0.9], [1.0]]) + 0.08 * rng.normal(size=v.shape))
    t = JuelicherBending(f, q, 2.08293e-4, area)
    F = t.forces(x)
    G = central_gradient(t.energy, x, h=1e-6)
    assert np.abs(F - G).max() < 1e-6 * np.abs(G).max()
    assert t.exact_gradient


def test_sign_convention_and_sphere_value():
    """H_i = 1/R on a sphere (positive where convex), E -> 8 pi kB, the E = 2 kB sum H^2 A of Meyer's term."""
    v, f, q = _mesh(4)
    H, A = juelicher_curvature(2.5 * v, f, q)
    assert np.median(H) * 2.5 == pytest.approx(1.0, abs=2e-3) and H.min() > 0
    assert A.sum() == pytest.approx(sum(0.5 * np.linalg.norm(np.cross(*(2.5 * (v[:, f[:, k]] - v[:, f[:, 0]])
                                                                          for k in (1, 2)), axis=0), axis=0)))
    t = JuelicherBending(f, q, 0.3)
    # scale-free: the same energy at every radius
    assert t.energy(np.ascontiguousarray(2.5 * v)) == pytest.approx(t.energy(np.ascontiguousarray(v)), rel=1e-12)
    assert t.energy(np.ascontiguousarray(v)) == pytest.approx(8 * math.pi * 0.3, rel=1e-3)
    # the dimple of the biconcave shape has negative mean curvature
    vr, fr, qr = _mesh(3)
    Hr, _ = juelicher_curvature(biconcave(vr, 1.0, **RBC_SHAPE), fr, qr)
    assert Hr[np.argmax(vr[0])] < 0


def test_sphere_energy_converges_at_second_order():
    err = []
    for s in (2, 3, 4, 5):
        v, f, q = _mesh(s)
        err.append(JuelicherBending(f, q, 1.0).energy(np.ascontiguousarray(v)) / (8 * math.pi) - 1.0)
    orders = [math.log2(abs(a / b)) for a, b in zip(err, err[1:])]
    # measured: 7.5e-3, 1.9e-3, 4.8e-4, 1.2e-4 (162 ... 10242 nodes), orders 1.98, 2.00, 2.00
    assert abs(err[1]) < 2.5e-3 and all(1.9 < p < 2.1 for p in orders), (err, orders)


def test_rbc_energy_and_weak_force_converge_to_the_continuum():
    E_ref = continuum_energy(**RBC_SHAPE)
    W_ref = continuum_work(**RBC_SHAPE)
    eE, eW = [], []
    for s in (2, 3, 4):
        v, f, q = _mesh(s)
        x = np.ascontiguousarray(biconcave(v, 1.0, **RBC_SHAPE))
        t = JuelicherBending(f, q, 1.0)
        eE.append(abs(t.energy(x) / E_ref - 1.0))
        eW.append(abs((t.forces(x) * smooth_field(x)).sum() / W_ref - 1.0))
    oE = [math.log2(a / b) for a, b in zip(eE, eE[1:])]
    # measured: energy 4.1e-2, 1.2e-2, 3.0e-3 (orders 1.81, 1.95); weak force 1.8e-2, 7.6e-3, 1.8e-3 (orders
    # 1.2, 2.05: 162 nodes are before the asymptotic range)
    assert eE[1] < 0.015 and all(p > 1.7 for p in oE), (eE, oE)
    assert eW[-1] < 3e-3 and math.log2(eW[1] / eW[2]) > 1.8, eW


def test_energy_invariant_under_rigid_motions_and_forces_rotate_with_the_mesh():
    rng = np.random.default_rng(11)
    v, f, q = _mesh(2)
    x = np.ascontiguousarray(biconcave(v, 4.0, **RBC_SHAPE) + 0.05 * rng.normal(size=v.shape))
    t = JuelicherBending(f, q, 0.7)
    E, F = t.energy(x), t.forces(x)
    R = _rotation(rng)
    y = np.ascontiguousarray(R @ x + np.array([[3.0], [-7.0], [0.5]]))
    assert t.energy(y) == pytest.approx(E, rel=1e-12)
    assert np.abs(t.forces(y) - R @ F).max() < 1e-10 * np.abs(F).max()


def test_no_net_force_or_torque():
    rng = np.random.default_rng(2)
    v, f, q = _mesh(3)
    x = np.ascontiguousarray(biconcave(v, 9.0, **RBC_SHAPE) + 0.1 * rng.normal(size=v.shape) + 5.0)
    F = JuelicherBending(f, q, 2e-4).forces(x)
    scale = np.abs(F).max()
    assert np.abs(F.sum(1)).max() < 1e-11 * scale * x.shape[1]
    assert np.abs(np.cross(x.T, F.T).sum(0)).max() < 1e-10 * scale * np.abs(x).max() * x.shape[1]


def test_pointwise_limitation_at_the_five_fold_vertices_and_the_mixed_area():
    """The known limit of the edge-based H with barycentric areas (docs/membranes.md): at the 12 five-fold
    vertices of the icosphere H_i is 14.6% off 1/R at every refinement, so the force there stays ~1.05 kB/R (a
    point force: its density grows as 1/h^2) while Meyer's force vanishes with refinement. With the mixed
    (Voronoi) areas H_i converges at second order at every vertex and the force density stays bounded."""
    dens, meyer = [], []
    for s in (3, 4):
        v, f, q = _mesh(s)
        x = np.ascontiguousarray(v)
        H, _ = juelicher_curvature(v, f, q)
        five = np.bincount(f.ravel()) == 5
        assert np.abs(H[five] - 1).max() == pytest.approx(0.146, abs=0.002)
        Fj = np.linalg.norm(JuelicherBending(f, q, 1.0).forces(x), axis=0)
        assert 1.0 < Fj[five].max() < 1.1
        Hm, Am = juelicher_curvature(v, f, q, "mixed")
        assert np.abs(Hm - 1).max() < 4e-3 / 4 ** (s - 3)
        dens.append((np.linalg.norm(JuelicherBending(f, q, 1.0, "mixed").forces(x), axis=0) / Am).max())
        # Meyer's force *density* (per mixed area: its nodal force is a density times an area ~ h^2, which would
        # pass any bound on a fine mesh), against the sphere's zero
        meyer.append((np.linalg.norm(MeyerBending(f, 1.0).forces(x), axis=0) / Am).max())
    # measured 0.069, 0.062 kB/R^3 (barycentric: 69, 279): bounded, not converging to the sphere's zero
    assert dens[1] < dens[0] < 0.08
    # Meyer's: 2.7e-2, 1.2e-2 kB/R^3 at 642, 2562 nodes (it falls, more slowly at finer meshes: 8.3e-3 at 10242)
    assert meyer[1] < 0.6 * meyer[0] < 0.02


def test_meyer_energy_is_the_same_continuum_energy():
    """Both discretisations approximate 2 kB int H^2 dA with the same kB: within 1% at 2562 nodes (RBC)."""
    v, f, q = _mesh(4)
    x = np.ascontiguousarray(biconcave(v, 9.0, **RBC_SHAPE))
    ej = JuelicherBending(f, q, 2e-4).energy(x)
    em = helfrich_energy(x, f, 2e-4)
    assert ej == pytest.approx(em, rel=0.01)
    assert ej == pytest.approx(2e-4 * continuum_energy(**RBC_SHAPE), rel=0.005)


# ------------------------------------------------------------------------------------------ the key
def test_bending_key_default_keeps_every_hash():
    assert BENDINGS == rbc_module.BENDINGS and BENDINGS[0] == "meyer"
    for cls in (RbcStokesConfig, RbcLbmConfig):
        assert "bending" not in cls().as_dict()
        assert cls(bending="juelicher").as_dict()["bending"] == "juelicher"
    assert "bending" not in RunConfig.from_flat("rbc_stokes", {}).flat()
    assert "bending" not in resolve_rbc_lbm({"preset": "half", "engine": "slit"}).as_dict()
    names = {type(t).name for t in RbcLbmConfig(bending="juelicher").make_particle().terms}
    assert "juelicher_bending" in names and "meyer_bending" not in names
    names = {type(t).name for t in RbcStokesConfig().make_particle().terms}
    assert "meyer_bending" in names
    with pytest.raises(ParameterError, match="^bending: must be one of meyer, juelicher"):
        RbcStokesConfig(bending="helfrich")
    with pytest.raises(ParameterError, match="^bending: chooses the RBC's bending"):
        RbcLbmConfig(particle="capsule", bending="juelicher")
    with pytest.raises(ParameterError, match="^bending"):
        red_blood_cell(bending="dihedral")


def test_short_stokesian_rbc_run_with_juelicher_bending_keeps_its_volume(tmp_path):
    from softprop.api import run

    r = run("rbc_stokes", {"periods": 1, "subdivisions": 2, "T1": 2000.0, "rtol": 1e-4, "bending": "juelicher"},
            out_dir=tmp_path)
    assert r.summary["params"]["bending"] == "juelicher"
    assert len(r.summary["dx"]) == 1 and np.isfinite(r.summary["dx"]).all()
    assert abs(r.summary["volume_change"]) < 0.01


def test_the_docs_table_is_the_benchmark_json():
    """docs/membranes.md's accuracy table is the one `python -m benchmarks.bending_accuracy --write-docs` writes
    from studies/bending_accuracy.json."""
    data = json.loads(OUT.read_text())
    assert docs_block(data) in DOC.read_text()
    assert [r["nodes"] for r in data["rows"]][:3] == [162, 642, 2562]


def test_the_docs_controls_table_is_the_benchmark_json():
    """docs/membranes.md's control table is `python -m benchmarks.bending_controls --write-docs` of the three
    studies/bending_controls_*.json."""
    from benchmarks import bending_controls

    data = bending_controls.load_all()
    assert set(data) == set(BENDINGS)
    assert bending_controls.docs_block(data) in DOC.read_text()
