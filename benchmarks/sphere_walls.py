"""The immersed-boundary sphere between the slit walls against Faxen's two-wall series (issue 38, item 3).

    python -m benchmarks.sphere_walls [--r0 3,4.5,6,9] [--kernels peskin4,roma3,hat2] [--subdivisions S]
                                      [--json PATH]
    python -m benchmarks.sphere_walls --table [--json PATH]     # the markdown table of the JSON
    python -m benchmarks.sphere_walls --update-docs             # rewrite that table in docs/slit.md

A rigid sphere of radius R (an icosphere of mesh edge 0.45-0.68 dx) translates along x at unit velocity on the
mid-plane of the slit engine's channel (``SlitStokes``: walls at +-ny/2, h = ny/2 = R / 0.375, the walled RBC's
confinement chi; periodic box L = 3 ny along x and z, the k = 0 mode that of the infinite slit as in
tests/validation/test_slit_walls.py). The sphere is pushed by a uniform traction (node forces by node area, total
F along x: the exact traction of a translating sphere in unbounded Stokes flow, and what a very stiff capsule
pushed by a body force carries), its velocity U the area-weighted mean of the interpolated node velocities (the
rigid-body projection of the frozen cell; M f = U for a rigid set of nodes by conjugate gradients does not converge
at these mesh edges, the mobility matrix of nodes closer than the kernel's width being near-singular). The
effective hydrodynamic radius a_h is the radius whose drag Faxen's series gives at the same h:
F = 6 pi eta a_h U / K(a_h / h), K the packaged table (``softprop/data/faxen_two_walls.csv``). a_h / R - 1 is the
immersed sphere's error at that resolution (the kernel adds to the radius: a_h - R is in dx).
"""
from __future__ import annotations

import argparse
import csv
import json
import time
from importlib import resources
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "benchmarks" / "data" / "sphere_walls.json"
DOCS = ROOT / "docs" / "slit.md"
BEGIN = "<!-- sphere-table: begin (python -m benchmarks.sphere_walls --update-docs) -->"
END = "<!-- sphere-table: end -->"
#: the confinement R/h of every case (the walled RBC's chi)
CHI = 0.375
#: icosphere subdivisions per resolution (the mesh edge 0.45-0.68 dx)
SUBDIVISIONS = {3.0: 3, 4.5: 3, 6.0: 4, 9.0: 4}


def faxen_table():
    """(lambda, K) of ``softprop/data/faxen_two_walls.csv``: K = U 6 pi eta a / F of a sphere midway between two
    walls at lambda = a/h."""
    text = resources.files("softprop.data").joinpath("faxen_two_walls.csv").read_text()
    rows = [r for r in csv.reader(line for line in text.splitlines() if not line.startswith("#"))]
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    return data[:, 0], data[:, 1]


def faxen(lam):
    lam_t, k_t = faxen_table()
    return np.interp(lam, lam_t, k_t)


def sphere_drag(r0: float, kernel: str = "peskin4", subdivisions: int | None = None, box: int = 3):
    from softprop.hydro.slit import SlitStokes, node_laplacian
    from softprop.lbm.ibm import ImmersedBoundary
    from softprop.models.particles.mesh import icosphere, mean_edge_length

    ny = int(round(2 * r0 / CHI))
    L = box * ny
    eta = 1.0
    sub = SUBDIVISIONS.get(float(r0), 3) if subdivisions is None else subdivisions
    v, faces = icosphere(sub)
    x = np.ascontiguousarray(r0 * v + np.array([[L / 2], [0.0], [L / 2]]))
    n = x.shape[1]
    s = SlitStokes(L, ny, L, eta=eta)
    ib = ImmersedBoundary(ny, kernel)
    f = np.zeros(s.shape)
    sup = ib.support(x, f.shape)
    lap = node_laplacian(ny)
    P = s.poiseuille(1.0)

    def matvec(q):
        F = np.ascontiguousarray(q.reshape(3, n))
        f[...] = 0.0
        ib.spread(F, x, f, support=sup)
        fbar = f.mean(axis=(0, 2))  # (ny, 3)
        f[...] -= fbar[None, :, None, :]
        u = s.solve(f)
        for c in (0, 2):  # the k = 0 mode of the infinite slit (mean of its two k -> 0 limits)
            u_np = np.linalg.solve(lap, -fbar[:, c] / eta)
            u[..., c] += (u_np - 0.5 * P * u_np.sum() / P.sum())[None, :, None]
        return ib.interpolate(u, x, support=sup).ravel()

    # a uniform traction is the exact traction of a translating sphere (unbounded; near the walls it is not, to
    # O(lambda^3)): node forces by node area, the sphere's velocity the area-weighted mean of its nodes'
    tri = x[:, faces]  # (3, faces, 3 corners)
    fa = 0.5 * np.linalg.norm(np.cross(tri[..., 1] - tri[..., 0], tri[..., 2] - tri[..., 0], axis=0), axis=0)
    w = np.zeros(n)
    for c in range(3):
        np.add.at(w, faces[:, c], fa / 3)
    w /= w.sum()
    t0 = time.perf_counter()
    q = np.zeros((3, n))
    q[0] = w  # total force 1 along x
    u = matvec(q.ravel()).reshape(3, n)
    U = (u * w).sum(axis=1)
    F = np.array([1.0, 0.0, 0.0]) / U[0]
    h = ny / 2
    zeta = F[0]  # drag per unit velocity
    # a_h: 6 pi eta a / K(a / h) = zeta (fixed point; K is smooth and the map contracts)
    a = r0
    for _ in range(200):
        a = zeta * faxen(a / h) / (6 * np.pi * eta)
    return {"r0": r0, "kernel": kernel, "ny": ny, "L": L, "nodes": n, "subdivisions": sub,
            "edge_over_dx": float(mean_edge_length(x, faces)), "h": h, "drag": float(zeta),
            "force": F.tolist(), "wall_s": time.perf_counter() - t0,
            "a_h": float(a), "a_h_over_R": float(a / r0), "a_h_minus_R": float(a - r0),
            "faxen_K_at_R": float(faxen(r0 / h)), "drag_over_faxen_at_R": float(zeta * faxen(r0 / h)
                                                                                 / (6 * np.pi * eta * r0))}


def table(data: dict) -> str:
    """The markdown table of docs/slit.md (the immersed sphere against Faxen) from the JSON ``data``."""
    rows = sorted(data["rows"], key=lambda r: (r["kernel"], r["subdivisions"] != SUBDIVISIONS.get(r["r0"]), r["r0"],
                                               r["nodes"]))
    out = ["| kernel | r0 = R (dx) | nodes | edge (dx) | 2h (dx) | box | a_h / R | a_h - R (dx) | drag / Faxen at R |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        out.append(f"| {r['kernel']} | {r['r0']:g} | {r['nodes']} | {r['edge_over_dx']:.2f} | {2 * r['h']:g} | "
                   f"{r['L']} x {2 * r['h']:g} x {r['L']} | {r['a_h_over_R']:.4f} | {r['a_h_minus_R']:.3f} | "
                   f"{r['drag_over_faxen_at_R']:.4f} |")
    return "\n".join(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--r0", default="3,4.5,6,9")
    ap.add_argument("--kernels", default="peskin4,hat2")
    ap.add_argument("--subdivisions", type=int, default=None, help="the mesh (default: SUBDIVISIONS per r0)")
    ap.add_argument("--json", default=str(JSON))
    ap.add_argument("--table", action="store_true", help="print the table of the JSON and exit")
    ap.add_argument("--update-docs", action="store_true", help="rewrite the table in docs/slit.md and exit")
    a = ap.parse_args(argv)
    path = Path(a.json)
    data = json.loads(path.read_text()) if path.exists() else {"rows": []}
    if a.table:
        print(table(data))
        return data
    if a.update_docs:
        text = DOCS.read_text()
        i, j = text.index(BEGIN), text.index(END)
        DOCS.write_text(text[:i + len(BEGIN)] + "\n" + table(data) + "\n" + text[j:])
        return data
    for kernel in a.kernels.split(","):
        for r0 in (float(v) for v in a.r0.split(",")):
            row = sphere_drag(r0, kernel, a.subdivisions)
            key = (r0, kernel, row["subdivisions"])
            data["rows"] = [r for r in data["rows"] if (r["r0"], r["kernel"], r["subdivisions"]) != key] + [row]
            print(json.dumps({k: row[k] for k in ("r0", "kernel", "nodes", "edge_over_dx", "a_h_over_R",
                                                    "a_h_minus_R", "wall_s")}), flush=True)
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(data, indent=1))
    return data


if __name__ == "__main__":
    main()
