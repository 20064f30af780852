"""Capsule step (all membrane forces + RPY product + flow) with numba against plain numpy, same state,
same process; the RPY product against pystokes 2.3.2 (no overlap correction) if it is installed; and the RBC's
force evaluation (Skalak + Meyer bending with its rigid-body projection + volume) with the projection in numba
against the same projection in numpy (the implementation before 2026-12-16), at 162 and 642 nodes.

    python benchmarks/bench_capsule.py [--out FILE]
"""
from __future__ import annotations

import argparse
import json

import platform
from pathlib import Path

import numpy as np

from benchmarks.bench_step import bench
from softprop.flows.profiles import PlanePoiseuille
from softprop.hydro.mobility import Mobility, apply_numpy
from softprop.models.mechanics.membrane import MeyerBending
from softprop.models.particles import capsule, red_blood_cell


def np_strain(x, t):
    f = t.faces
    q1 = x[:, f[:, 1]] - x[:, f[:, 0]]
    q2 = x[:, f[:, 2]] - x[:, f[:, 0]]
    g11, g12, g22 = (q1 * q1).sum(0), (q1 * q2).sum(0), (q2 * q2).sum(0)
    m11, m12, m22 = t.M.T

    detC = (g11 * g22 - g12**2) / t.detP2
    I2 = detC - 1
    w1 = 0.5 * t.kappa_S
    w2 = -0.5 * t.kappa_S / (I2 + 1) ** 2
    s2 = w2 / t.detP2
    c11 = t.A0 * (2 * w1 * m11 + 2 * s2 * g22)
    c12 = t.A0 * (2 * w1 * m12 - 2 * s2 * g12)
    c22 = t.A0 * (2 * w1 * m22 + 2 * s2 * g11)
    fb = -(c11 * q1 + c12 * q2)
    fc = -(c12 * q1 + c22 * q2)
    out = np.zeros_like(x)
    n = x.shape[1]
    for d in range(3):
        out[d] += np.bincount(f[:, 1], fb[d], n) + np.bincount(f[:, 2], fc[d], n) \
            - np.bincount(f[:, 0], fb[d] + fc[d], n)

    return out


def np_dihedral(x, t):
    i, j, k, l = t.quads.T
    a = x[:, j] - x[:, i]
    b = x[:, k] - x[:, i]
    c = x[:, i] - x[:, j]
    d = x[:, l] - x[:, j]
    n1 = np.cross(a, b, axis=0)
    n2 = np.cross(c, d, axis=0)
    l1 = np.linalg.norm(n1, axis=0)
    l2 = np.linalg.norm(n2, axis=0)
    cb = (n1 * n2).sum(0) / (l1 * l2)
    s = -0.5 * t.kappa_B
    g1 = s * (n2 / (l1 * l2) - cb * n1 / l1**2)
    g2 = s * (n1 / (l1 * l2) - cb * n2 / l2**2)
    fj = np.cross(b, g1, axis=0)
    fk = np.cross(g1, a, axis=0)
    gi = np.cross(d, g2, axis=0)
    gl = np.cross(g2, c, axis=0)
    out = np.zeros_like(x)
    n = x.shape[1]
    for q in range(3):
        out[q] -= np.bincount(j, fj[q] - gi[q] - gl[q], n) + np.bincount(k, fk[q], n) \
            + np.bincount(i, -(fj[q] + fk[q]) + gi[q], n) + np.bincount(l, gl[q], n)
    return out


def np_volume(x, t):
    f = t.faces
    a, b, c = x[:, f[:, 0]], x[:, f[:, 1]], x[:, f[:, 2]]
    V = (a * np.cross(b, c, axis=0)).sum() / 6
    coef = 2 * t.kappa_V / t.V0 * (V - t.V0)
    out = np.zeros_like(x)
    n = x.shape[1]
    for r in range(3):
        idx = f[:, r]
        g = np.cross(x[:, f[:, (r + 1) % 3]], x[:, f[:, (r + 2) % 3]], axis=0) / 6
        for d in range(3):
            out[d] -= coef * np.bincount(idx, g[d], n)
    return out


def np_remove_rigid(x, F):
    """Numpy projection of the rigid-body part of F (net force, torque about the centre), in place."""
    F -= F.mean(axis=1, keepdims=True)
    r = x - x.mean(axis=1, keepdims=True)
    tau = np.cross(r.T, F.T).sum(0)
    I = (r * r).sum() * np.eye(3) - r @ r.T
    F -= np.cross(np.linalg.solve(I, tau), r.T).T
    return F


def rbc_case(subdivisions):
    """RBC force evaluation with the numba projection against the numpy one (same state, same process)."""
    p = red_blood_cell(subdivisions=subdivisions)
    rng = np.random.default_rng(3)
    x0 = p.instance()
    x = np.ascontiguousarray(x0 * np.array([[1.03], [0.98], [1.0]]) + 0.05 * rng.normal(size=x0.shape))
    strain, bend, vol = p.terms
    F = np.zeros_like(x)
    raw = MeyerBending(bend.faces, bend.kappa_B, momentum_correction=False)

    def numpy_forces():
        F[:] = 0.0
        strain.add_forces(x, F)
        vol.add_forces(x, F)
        G = np.zeros_like(x)
        raw.add_forces(x, G)
        F[:] += np_remove_rigid(x, G)

    numpy_forces()
    ref = F.copy()
    p.forces(x, F)
    diff = float(np.abs(F - ref).max() / np.abs(ref).max())
    t_nb = bench(lambda: p.forces(x, F), 5)
    t_np = bench(numpy_forces, 5)
    n = x.shape[1]
    print(f"RBC forces ({n} nodes, Skalak + Meyer + volume): numba projection {t_nb * 1e6:.1f} us, numpy "
          f"projection {t_np * 1e6:.1f} us, ratio {t_np / t_nb:.2f} (max rel. diff {diff:.1e})")
    return dict(case=f"rbc{n}_forces", numba_s=t_nb, numpy_projection_s=t_np, ratio_numpy_over_numba=t_np / t_nb,
                relative_difference=diff)


def numpy_capsule_step(x, p, mob, w, amp, dt):
    s, b, v = p.terms
    F = np_strain(x, s) + np_dihedral(x, b) + np_volume(x, v)
    u = apply_numpy(x, F, mob.eta, mob.a, "rpy")
    u[0] += amp * (1 - x[1] ** 2 / w**2)
    return x + dt * u


def numba_capsule_step(x, p, mob, prof, amp, dt, F, v):
    p.forces(x, F)
    mob.apply(x, F, v)
    prof.add_velocity(x, amp, v)
    return x + dt * v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_capsule.json"))
    args = ap.parse_args()
    p = capsule()
    rng = np.random.default_rng(2)
    x = np.ascontiguousarray(p.instance() * np.array([[1.05], [0.97], [1.0]]) + 0.02 * rng.normal(size=(3, 642)))
    mob = Mobility("rpy", 1.0, p.radius)
    prof = PlanePoiseuille(20.0)
    F = np.zeros_like(x)
    v = np.zeros_like(x)
    a = numba_capsule_step(x, p, mob, prof, 1.5, 0.05, F, v)
    b = numpy_capsule_step(x, p, mob, 20.0, 1.5, 0.05)
    diff = float(np.abs(a - b).max() / np.abs(a - x).max())
    t_nb = bench(lambda: numba_capsule_step(x, p, mob, prof, 1.5, 0.05, F, v), 5)
    t_np = bench(lambda: numpy_capsule_step(x, p, mob, 20.0, 1.5, 0.05), 5)
    t_forces = bench(lambda: p.forces(x, F), 5)
    t_rpy = bench(lambda: mob.apply(x, F, v), 5)
    res = dict(case="capsule642", numba_step_s=t_nb, numpy_step_s=t_np, ratio_numpy_over_numba=t_np / t_nb,
               membrane_forces_numba_s=t_forces, rpy_product_numba_s=t_rpy, relative_difference=diff)
    print(f"capsule step (642 nodes, NH + dihedral + volume + RPY): numba {t_nb * 1e3:.3f} ms, numpy "
          f"{t_np * 1e3:.2f} ms, numpy/numba = {t_np / t_nb:.1f} (max rel. diff {diff:.1e})")
    print(f"  membrane forces alone {t_forces * 1e6:.1f} us, RPY product alone {t_rpy * 1e3:.3f} ms")
    try:
        from pystokes.unbounded import Rbm

        rbm = Rbm(radius=p.radius, particles=642, viscosity=1.0)
        r = np.ascontiguousarray(x.reshape(-1))
        Fl = np.ascontiguousarray(F.reshape(-1))
        vv = np.zeros(3 * 642)

        def ps():
            vv[:] = 0.0
            rbm.mobilityTT(vv, r, Fl)

        ps()
        t_ps = bench(ps, 5)
        ours = np.zeros_like(x)
        mob.apply(x, F, ours)
        far = float(np.abs(vv.reshape(3, -1) - ours).max() / np.abs(ours).max())
        res.update(pystokes_mobilityTT_s=t_ps, ratio_pystokes_over_numba=t_ps / t_rpy, pystokes_max_rel_diff=far)
        print(f"  pystokes 2.3.2 mobilityTT {t_ps * 1e3:.3f} ms: pystokes/softprop = {t_ps / t_rpy:.2f} "
              f"(max rel. diff {far:.1e}; pystokes has no overlap correction)")
    except Exception as e:  # pragma: no cover - optional peer package
        res["pystokes"] = f"not available: {type(e).__name__}: {e}"
        print(f"  pystokes not available ({type(e).__name__})")
    rbc = [rbc_case(s) for s in (2, 3)]
    meta = dict(python=platform.python_version(), machine=platform.machine(), numpy=np.__version__)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(dict(meta=meta, results=[res, *rbc]), indent=1))
    print(f"wrote {out}")



if __name__ == "__main__":
    main()
