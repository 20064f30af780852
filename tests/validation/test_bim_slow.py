"""The free-space boundary-integral core (hydro/bim.py, docs/bim.md) at the finer meshes: sphere orders at
162 / 642 / 2562 nodes and the capsule in unbounded shear against Ramanujan & Pozrikidis (1998) at two meshes."""
import numpy as np
import pytest

from softprop.hydro.bim import (SingleLayer, heun, nodal_areas, nodal_normals, shear_rhs, solve_density,
                                sphere_mesh, volume_gradient)

pytestmark = pytest.mark.slow

STRAIN = np.array([[0.3, 0.5, 0.1], [0.5, -0.1, 0.2], [0.1, 0.2, -0.2]])


def _order(errors):
    return [float(np.log2(errors[i] / errors[i + 1])) for i in range(len(errors) - 1)]


def test_sphere_orders_to_2562_nodes():
    """Measured (docs/bim.md "Measured errors and orders"): translation 1.64e-2, 4.07e-3, 1.00e-3 (orders 2.01,
    2.02); strain 3.60e-2, 9.14e-3, 2.35e-3; GMRES drag 5.4e-3, 1.4e-3, 3.5e-4; volume rate 4.8e-4, 6.2e-5, 7.8e-6
    (orders 2.95, 2.99)."""
    U = np.array([1.0, 0.3, -0.2])
    rng = np.random.default_rng(0)
    C = rng.normal(size=(3, 10))
    tr, st, drag, vol = [], [], [], []
    for s in (2, 3, 4):
        x, f = sphere_mesh(s, 1.0)
        n = nodal_normals(x, f)
        A = nodal_areas(x, f)
        op = SingleLayer(f)
        tr.append(np.abs(op(x, np.repeat(1.5 * U[:, None], x.shape[1], 1)) - U[:, None]).max() / np.linalg.norm(U))
        st.append(np.abs(op(x, 5 * STRAIN @ n) - STRAIN @ x).max() / np.abs(STRAIN @ x).max())
        dens, info = solve_density(op, x, np.repeat(U[:, None], x.shape[1], 1), rtol=1e-9)
        assert info["converged"], info
        drag.append(np.linalg.norm((dens * A).sum(1) - 6 * np.pi * U) / np.linalg.norm(6 * np.pi * U))
        basis = np.vstack([np.ones(x.shape[1]), x, x**2, x[0] * x[1], x[1] * x[2], x[0] * x[2]])
        u = op(x, C @ basis)
        vol.append(abs((u * volume_gradient(x, f)).sum()) / (np.linalg.norm(u, axis=0) * A).sum())
    for name, e, lo in (("translation", tr, 1.9), ("strain", st, 1.9), ("drag", drag, 1.9), ("volume", vol, 2.7)):
        assert min(_order(e)) > lo, (name, e)
    assert tr[2] < 1.1e-3 and st[2] < 2.5e-3 and drag[2] < 4e-4 and vol[2] < 1e-5, (tr, st, drag, vol)


def _capsule_D(Ca: float, subdivisions: int, strain: float, dt_per_edge: float = 0.5):
    from softprop.analysis.shape import taylor_deformation
    from softprop.models.particles.capsule import capsule, edge_for_radius
    from softprop.models.particles.mesh import volume

    b = edge_for_radius(1.0, subdivisions)
    p = capsule(a=0.2 * b, b=b, kS=1.0, kB=0.0, kV=0.0, subdivisions=subdivisions)
    rate = Ca * 3 * p.stiffness / p.r0  # the table's Ca = mu rate r0 / E_s, E_s = 3 G_s
    T = strain / rate
    steps = int(np.ceil(T / (dt_per_edge * b)))
    x0 = p.instance()
    Ds = []
    x = heun(shear_rhs(SingleLayer(p.faces), p.forces, rate), x0, T / steps, steps, every=max(1, steps // 10),
             callback=lambda k, x: Ds.append(taylor_deformation(x, p.faces)[0]))
    return {"D": taylor_deformation(x, p.faces)[0], "D_earlier": Ds[-2],
            "angle_deg": float(np.degrees(taylor_deformation(x, p.faces)[3])),
            "volume_change": volume(x, p.faces) / volume(x0, p.faces) - 1}


def test_capsule_shear_meshes_against_the_table():
    """Ca = 0.2 at 162 / 642 / 2562 nodes to strain 8 and Ca = 0.05 at 162 / 642 to strain 4 (viscosity ratio 1, no
    volume penalty, no bending; the table is a band of about +-10% read from plots). Measured: Ca = 0.2: D = 0.5241,
    0.5244, 0.5245 (+4.9%), volume change -2.4%, -0.51%, -0.091%; Ca = 0.05: D = 0.2745, 0.2698 (+8%), volume
    -1.3%, -0.21% (at 162 nodes D creeps up past strain 4 as the volume is lost: 0.284 at strain 8)."""
    from softprop.apps.experiments.validation import load_reference

    ref = load_reference("capsule_shear_taylor_deformation.csv")
    res = {}
    for Ca, s, strain in ((0.2, 2, 8.0), (0.2, 3, 8.0), (0.2, 4, 8.0), (0.05, 2, 4.0), (0.05, 3, 4.0)):
        r = _capsule_D(Ca, s, strain=strain)
        res[(Ca, s)] = r
        print(f"Ca={Ca} s={s}: {r}", flush=True)
        Dref = float(ref["D_approx"][np.isclose(ref["Ca"], Ca)][0])
        assert r["D"] == pytest.approx(Dref, rel=0.12), (Ca, s, r)
        assert abs(r["D"] - r["D_earlier"]) < 0.01, (Ca, s, r)  # steady
    # mesh convergence of D (the BIM's own), and of its volume conservation
    for Ca in (0.2, 0.05):
        assert res[(Ca, 3)]["D"] == pytest.approx(res[(Ca, 2)]["D"], rel=0.03), res
        assert abs(res[(Ca, 3)]["volume_change"]) < abs(res[(Ca, 2)]["volume_change"]) / 3, res
    assert res[(0.2, 4)]["D"] == pytest.approx(res[(0.2, 3)]["D"], rel=0.01), res
    assert abs(res[(0.2, 4)]["volume_change"]) < abs(res[(0.2, 3)]["volume_change"]) / 3, res


def test_capsule_walls_study_reproduces_its_json(tmp_path):
    """benchmarks/bim_capsule_walls.py --quick (162 nodes, W = 4 and 8 r0, the three coarser grids; ~1 min)
    reproduces the committed JSON's D and volume change at the same points (the study is deterministic: 1e-10)."""
    import json

    from benchmarks.bim_capsule_walls import JSON, main

    out = tmp_path / "q.json"
    main(["--quick", "--json", str(out)])
    new = json.loads(out.read_text())["runs"]
    old = {(r["nodes"], r["half_gap"], round(r.get("alpha_dx", 0.0), 9)): r for r in json.loads(JSON.read_text())["runs"]}
    for r in new:
        ref = old[(r["nodes"], r["half_gap"], round(r.get("alpha_dx", 0.0), 9))]
        assert r["D"] == pytest.approx(ref["D"], rel=1e-10, abs=0)
        assert r["volume_change"] == pytest.approx(ref["volume_change"], rel=1e-8, abs=1e-14)


def test_mesh_study_reproduces_its_coarsest_mesh():
    """benchmarks/bim_mesh.py's 162-node forward section (preset half, C1 = 0.03, ~1 min) replays the JSON's row:
    the run core is deterministic, so the committed study is the code's."""
    import json

    from benchmarks.bim_mesh import JSON, forward_section

    if not JSON.exists():
        pytest.skip("benchmarks/data/bim_mesh_half.json not written yet")
    ref = json.loads(JSON.read_text())["meshes"]["2"]
    r = forward_section(2, ref["C1"])
    assert r["v_over_u"] == pytest.approx(ref["v_over_u"], rel=1e-9)
    assert r["dy_over_d0"] == pytest.approx(ref["dy_over_d0"], rel=1e-9)
    assert r["steps"] == ref["steps"] and r["rhs_evaluations"] == ref["rhs_evaluations"]
