"""Accuracy of the two discrete Helfrich bending models against the continuum (issue 38 item 2).

MeyerBending (Meyer et al. 2003 operators; not an exact gradient) and JuelicherBending (Jülicher 1996 edge-based
energy, exact gradient), both for E = 2 kB int H^2 dA (H the mean curvature, 1/R on a sphere; c0 = 0), on the
icosphere of 3/4/5 subdivisions (642 / 2562 / 10242 nodes) and on the Evans-Fung biconcave RBC the particle uses
(``particles.mesh.biconcave``):

* sphere: the energy against 8 pi kB, the residual force density |F_i| / A_i (zero in the continuum);
* RBC: the energy against a Gauss-Legendre quadrature of the parametric surface, and the force density at every
  node against the shape equation's 2 kB [Delta_s H + 2 H (H^2 - K)] n (the surface of revolution's curvatures in
  closed form, Delta_s H by Fourier differentiation along the meridian);
* the force against -grad E of the model's own energy by central differences (Meyer's energy: 2 kB sum H_i^2 A_i
  with its mixed areas), the cost of a force evaluation.

Observed orders are log2 of the error ratio between successive subdivisions (the edge halves).

    python -m benchmarks.bending_accuracy [--levels 3 4 5] [--fd-levels 3 4 5] [--out studies/bending_accuracy.json]
    python -m benchmarks.bending_accuracy --write-docs   # docs/membranes.md's table from the JSON
"""
from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from benchmarks.common import marked_block, write_marked_block

from softprop.models.mechanics.membrane import JuelicherBending, MeyerBending, curvatures
from softprop.models.particles.mesh import MeshTopology, biconcave, icosphere
from softprop.models.particles.rbc import RBC_SHAPE

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "studies" / "bending_accuracy.json"
DOC = ROOT / "docs" / "membranes.md"
MARK = "bending:accuracy"


# ------------------------------------------------------------------------------------- the continuum RBC
def _meridian(alpha, r0=1.0, C0=0.207, C2=2.003, C4=-1.123):
    """r, h and their first two derivatives along the meridian angle alpha in [0, pi] of the Evans-Fung surface:
    r = r0 sin(alpha), h = (r0/2) cos(alpha) (C0 + C2 sin^2 + C4 sin^4) = (r0/2) sum_m a_m cos(m alpha)."""
    a = {1: C0 + C2 / 4 + C4 / 8, 3: -C2 / 4 - 3 * C4 / 16, 5: C4 / 16}
    r, r1, r2 = r0 * np.sin(alpha), r0 * np.cos(alpha), -r0 * np.sin(alpha)
    h = sum(0.5 * r0 * c * np.cos(m * alpha) for m, c in a.items())
    h1 = sum(-0.5 * r0 * c * m * np.sin(m * alpha) for m, c in a.items())
    h2 = sum(-0.5 * r0 * c * m * m * np.cos(m * alpha) for m, c in a.items())
    return r, r1, r2, h, h1, h2


def _curvature(alpha, **shape):
    """(H, K, ds/dalpha, r) of the surface of revolution about x, point (h, r cos phi, r sin phi), outward normal
    (r', -h' cos phi, -h' sin phi)/s (H = 1/R on a sphere)."""
    r, r1, r2, h, h1, h2 = _meridian(alpha, **shape)
    s = np.sqrt(r1 * r1 + h1 * h1)
    k_mer = (h1 * r2 - r1 * h2) / s**3
    pole = np.abs(np.sin(alpha)) < 1e-9
    # at the poles (r = 0, an umbilic) the parallel curvature -h'/(r s) is its limit -h''/(r' s)
    k_par = np.where(pole, -h2 / np.where(pole, r1 * s, 1.0), -h1 / np.where(pole, 1.0, r * s))
    return 0.5 * (k_mer + k_par), k_mer * k_par, s, r


def continuum_energy(n=400, **shape) -> float:
    """2 int H^2 dA (kB = 1) of the surface by n-point Gauss-Legendre in alpha on (0, pi)."""
    t, w = np.polynomial.legendre.leggauss(n)
    alpha = 0.5 * math.pi * (t + 1)
    H, _, s, r = _curvature(alpha, **shape)
    return float(2.0 * (0.5 * math.pi * w * H * H * 2 * math.pi * r * s).sum())


def continuum_force(alpha, phi, n=512, **shape):
    """The shape equation's force density 2 [Delta_s H + 2 H (H^2 - K)] n (kB = 1), (3, M), at the points
    (alpha, phi). H(alpha) is even and 2 pi-periodic: Delta_s H = (1/(r s)) d/dalpha ((r/s) dH/dalpha) by Fourier
    differentiation on a uniform grid offset from the poles, interpolated to alpha by its Fourier series."""
    g = (np.arange(n) + 0.5) * 2 * math.pi / n
    k = np.fft.fftfreq(n, 1.0 / n)
    H, _, s, r = _curvature(g, **shape)
    dH = np.fft.ifft(1j * k * np.fft.fft(H)).real
    lap = np.fft.ifft(1j * k * np.fft.fft(r / s * dH)).real / (r * s)
    c = np.fft.fft(lap) / n  # lap(alpha) = sum c_k exp(i k (alpha - g_0))
    au, inv = np.unique(np.asarray(alpha), return_inverse=True)
    lap_at = (c[None, :] * np.exp(1j * k[None, :] * (au[:, None] - g[0]))).sum(1).real[inv]
    Ha, Ka, sa, _ = _curvature(np.asarray(alpha), **shape)
    mag = 2.0 * (lap_at + 2.0 * Ha * (Ha * Ha - Ka))
    _, r1, _, _, h1, _ = _meridian(np.asarray(alpha), **shape)
    nrm = np.vstack([r1, -h1 * np.cos(phi), -h1 * np.sin(phi)]) / sa
    return mag * nrm


def smooth_field(P):
    """A smooth displacement field g(x), (3, M), for the weak form of the force."""
    X, Y, Z = P
    return np.vstack([X * X + 0.3 * Y, X * Y + Z * Z, np.sin(2 * Z) + X])


def continuum_work(n_alpha=200, n_phi=256, **shape) -> float:
    """int f . g dA (kB = 1, g = :func:`smooth_field`): the power of the continuum force on g, which
    sum_i F_i . g(x_i) of a discrete force approximates (weak convergence, insensitive to node-to-node noise)."""
    t, w = np.polynomial.legendre.leggauss(n_alpha)
    al, wa = 0.5 * math.pi * (t + 1), 0.5 * math.pi * w
    ph = np.arange(n_phi) * 2 * math.pi / n_phi
    a, p = (m.ravel() for m in np.meshgrid(al, ph, indexing="ij"))
    r, r1, _, h, h1, _ = _meridian(a, **shape)
    pts = np.vstack([h, r * np.cos(p), r * np.sin(p)])
    dA = np.repeat(wa, n_phi) * (2 * math.pi / n_phi) * r * np.sqrt(r1 * r1 + h1 * h1)
    return float(((continuum_force(a, p, **shape) * smooth_field(pts)).sum(0) * dA).sum())


# ------------------------------------------------------------------------------------- measurements
def _bending_terms(f, top, kB=1.0):
    return {"meyer": MeyerBending(f, kB), "juelicher": JuelicherBending(f, top.dihedral, kB),
            "juelicher_mixed": JuelicherBending(f, top.dihedral, kB, area="mixed")}


#: each model's own vertex area, by which its node force becomes a force density
OWN_AREA = {"meyer": "mixed", "juelicher": "barycentric", "juelicher_mixed": "mixed"}
MODELS = tuple(OWN_AREA)


def _areas(x, f):
    """(mixed Voronoi areas, barycentric areas) per node."""
    _, _, Amix, _ = curvatures(x, f)
    a, b, c = x[:, f[:, 0]], x[:, f[:, 1]], x[:, f[:, 2]]
    Af = 0.5 * np.linalg.norm(np.cross(b - a, c - a, axis=0), axis=0)
    Abar = np.zeros(x.shape[1])
    for r in range(3):
        np.add.at(Abar, f[:, r], Af / 3)
    return Amix, Abar


def _density_error(F, A, ref):
    """(L2 relative to the reference's L2 with the weights A, max |error| relative to max |ref|)."""
    d = F / A - ref
    l2 = math.sqrt((A * (d * d).sum(0)).sum() / max((A * (ref * ref).sum(0)).sum(), 1e-300))
    linf = np.linalg.norm(d, axis=0).max() / max(np.linalg.norm(ref, axis=0).max(), 1e-300)
    return l2, float(linf)


def _fd_gradient(energy, x, h):
    g = np.zeros_like(x)
    for d in range(3):
        for i in range(x.shape[1]):
            xp, xm = x.copy(), x.copy()
            xp[d, i] += h
            xm[d, i] -= h
            g[d, i] = -(energy(xp) - energy(xm)) / (2 * h)
    return g


def _timing(fn, n=20) -> float:
    fn()
    t = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - t) / n


def measure_level(s: int, fd: bool) -> dict:
    v, f = icosphere(s)
    top = MeshTopology(f, v.shape[1])
    row = {"subdivisions": s, "nodes": int(v.shape[1])}
    # the sphere, R = 1, kB = 1: E = 8 pi, F = 0
    xs = np.ascontiguousarray(v)
    Amix, Abar = _areas(xs, f)
    sph = {}
    for name, t in _bending_terms(f, top).items():
        F = t.forces(xs)
        A = Amix if OWN_AREA[name] == "mixed" else Abar
        sph[name] = {"energy_rel_error": t.energy(xs) / (8 * math.pi) - 1.0,
                     "force_density_max": float(np.linalg.norm(F / A, axis=0).max()),
                     "force_density_l2": math.sqrt((A * (F / A) ** 2).sum(0).sum() / (4 * math.pi))}
    row["sphere"] = sph
    # the RBC, r0 = 1 (bending is scale-free: E does not change with r0, force densities scale as 1/r0^3)
    x = np.ascontiguousarray(biconcave(v, 1.0, **RBC_SHAPE))
    alpha = np.arccos(np.clip(v[0], -1, 1))
    phi = np.arctan2(v[2], v[1])
    ref = continuum_force(alpha, phi, **RBC_SHAPE)
    E_ref = continuum_energy(**RBC_SHAPE)
    W_ref = continuum_work(**RBC_SHAPE)
    Amix, Abar = _areas(x, f)
    rbc = {}
    for name, t in _bending_terms(f, top).items():
        F = t.forces(x)
        own = Amix if OWN_AREA[name] == "mixed" else Abar
        l2, linf = _density_error(F, own, ref)
        l2m, linfm = _density_error(F, Amix, ref)
        rbc[name] = {"energy_rel_error": t.energy(x) / E_ref - 1.0, "force_l2": l2, "force_max": linf,
                     "force_l2_mixed_area": l2m, "force_max_mixed_area": linfm,
                     "work_rel_error": float((F * smooth_field(x)).sum() / W_ref - 1.0),
                     "force_ms": 1e3 * _timing(lambda: t.forces(x))}
        if fd:
            h = 1e-6 * 2 * math.pi / (10 * 2**s)
            G = _fd_gradient(t.energy, x, h)
            rbc[name]["gradient_rel_error"] = float(np.linalg.norm(F - G) / np.linalg.norm(G))
            rbc[name]["gradient_max_error"] = float(np.abs(F - G).max() / np.abs(G).max())
    dM, dJ, dJm = (t.forces(x) for t in _bending_terms(f, top).values())
    rbc["meyer_vs_juelicher_l2"] = float(np.linalg.norm(dM - dJ) / np.linalg.norm(dJ))
    rbc["meyer_vs_juelicher_mixed_l2"] = float(np.linalg.norm(dM - dJm) / np.linalg.norm(dJm))
    row["rbc"] = rbc
    return row


def orders(rows, path) -> list:
    """log2(e_s / e_{s+1}) of the quantity at ``path`` (a tuple of keys) between successive levels."""
    def get(r):
        for k in path:
            r = r[k]
        return abs(r)
    vals = [get(r) for r in rows]
    return [math.log2(a / b) if a > 0 and b > 0 else None for a, b in zip(vals, vals[1:])]


# ------------------------------------------------------------------------------------- the docs' table
def _fmt(v, nd=2):
    return "—" if v is None else f"{v:.{nd}e}".replace("e-0", "e-").replace("e+0", "e+")


def _ords(o):
    return ", ".join("—" if p is None else f"{p:.2f}" for p in o)


def render(data: dict) -> str:
    rows = data["rows"]
    n = " / ".join(str(r["nodes"]) for r in rows)
    head = " | ".join(f"{m} | order" for m in MODELS)
    lines = [f"| quantity (nodes {n}) | {head} |", "| --- |" + " --- | --- |" * len(MODELS)]

    def line(label, where, key):
        cells = []
        for m in MODELS:
            path = (where, m, key)
            have = [r for r in rows if _get(r, path) is not None]
            vals = [_get(r, path) for r in rows]
            cells.append(", ".join("—" if v is None else _fmt(abs(v)) for v in vals))
            cells.append("—" if key == "force_ms" else _ords(orders(have, path)))
        lines.append(f"| {label} | " + " | ".join(cells) + " |")

    for label, key in (("sphere: \\|E / 8π kB − 1\\|", "energy_rel_error"),
                       ("sphere: max \\|F_i\\| / A_i (kB / R³)", "force_density_max"),
                       ("sphere: L2 of F_i / A_i (kB / R³)", "force_density_l2")):
        line(label, "sphere", key)
    for label, key in (("RBC: \\|E / E_quad − 1\\|", "energy_rel_error"),
                       ("RBC: weak force, \\|Σ F_i·g(x_i) / ∫ f·g dA − 1\\|", "work_rel_error"),
                       ("RBC: force density F_i / A_i, relative L2 error", "force_l2"),
                       ("RBC: force density, relative max error", "force_max"),
                       ("RBC: force vs −grad E (FD), relative L2", "gradient_rel_error"),
                       ("RBC: force vs −grad E (FD), max / max", "gradient_max_error")):
        line(label, "rbc", key)
    return "\n".join(lines)


def _get(r, path):
    for k in path:
        if not isinstance(r, dict) or k not in r:
            return None
        r = r[k]
    return r


def docs_block(data: dict) -> str:
    return marked_block(MARK, render(data))


def write_docs(data: dict, doc: Path = DOC) -> None:
    write_marked_block(doc, MARK, render(data))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--levels", type=int, nargs="+", default=[3, 4, 5])
    ap.add_argument("--fd-levels", type=int, nargs="*", default=[3, 4, 5],
                    help="levels whose force is checked against -grad E by finite differences (6 N evaluations)")
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--write-docs", action="store_true", help="only rewrite docs/membranes.md's table from --out")
    args = ap.parse_args()
    if args.write_docs:
        write_docs(json.loads(Path(args.out).read_text()))
        return
    rows = []
    for s in args.levels:
        t0 = time.perf_counter()
        rows.append(measure_level(s, s in args.fd_levels))
        print(f"subdivisions {s}: {time.perf_counter() - t0:.0f} s", flush=True)
    E_ref = continuum_energy(**RBC_SHAPE)
    data = {"meta": {"date": time.strftime("%Y-%m-%d"), "machine": platform.node(), "python": platform.python_version(),
                     "rbc_energy_quadrature": E_ref,
                     "rbc_energy_quadrature_check": abs(continuum_energy(800, **RBC_SHAPE) - E_ref),
                     "rbc_work_quadrature": continuum_work(**RBC_SHAPE),
                     "rbc_work_quadrature_check": abs(continuum_work(400, 512, **RBC_SHAPE)
                                                      - continuum_work(**RBC_SHAPE)),
                     "convention": "E = 2 kB int H^2 dA, H = (k1 + k2)/2 (1/R on a sphere), c0 = 0; kB = 1, "
                                   "R = r0 = 1"},
            "rows": rows}
    Path(args.out).write_text(json.dumps(data, indent=1))
    print(render(data))


if __name__ == "__main__":
    main()
