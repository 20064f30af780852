"""Per-step cost of the Stokesian engine: numba kernels against plain numpy, same state, same process.

Cases: the minimal model (3 beads, Oseen), the ring (10 beads, Oseen) and a
642-bead spring network on a sphere (RPY), the capsule's size. One "step" is an
explicit Euler step: forces, mobility product, flow, update. Prints per-step
times and the ratio numpy / numba, and writes JSON (default
benchmarks/results/bench_step.json).

    python benchmarks/bench_step.py [--out FILE] [--repeat N]
"""
from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

import softprop
from softprop.flows.profiles import PlanePoiseuille
from softprop.hydro.mobility import Mobility, apply_numpy
from softprop.models.mechanics.springs import HarmonicBonds
from softprop.models.particles import minimal_model, ring_polymer
from softprop.models.particles.base import ParticleType


def sphere_network(n=642, radius=6.63, k=0.2, neighbours=6, seed=0):
    """n beads quasi-uniform on a sphere (Fibonacci lattice) joined to their nearest neighbours."""
    i = np.arange(n) + 0.5
    phi = np.arccos(1 - 2 * i / n)
    th = math.pi * (1 + 5**0.5) * i
    x = radius * np.vstack([np.cos(th) * np.sin(phi), np.sin(th) * np.sin(phi), np.cos(phi)])
    d = np.linalg.norm(x[:, :, None] - x[:, None, :], axis=0)
    pairs = set()
    for a in range(n):
        for b in np.argsort(d[a])[1:neighbours + 1]:
            pairs.add((min(a, b), max(a, b)))
    pairs = np.array(sorted(pairs))
    l0 = d[pairs[:, 0], pairs[:, 1]]
    bonds = HarmonicBonds(pairs, k, l0)
    return ParticleType("cloud", np.ascontiguousarray(x), [bonds], radius=0.2, r0=radius, stiffness=k)


# ---- plain numpy implementations of the same terms -------------------------------------------------
def np_bond_forces(x, term):
    d = x[:, term.bj] - x[:, term.bi]
    r = np.sqrt((d * d).sum(0))
    f = term.k * (r - term.l0) / r * d
    out = np.zeros_like(x)
    for c in range(3):
        out[c] += np.bincount(term.bi, f[c], x.shape[1]) - np.bincount(term.bj, f[c], x.shape[1])
    return out


def np_bend_forces(x, term):
    u = x[:, term.tp] - x[:, term.tc]
    v = x[:, term.tn] - x[:, term.tc]
    lu = np.sqrt((u * u).sum(0))
    lv = np.sqrt((v * v).sum(0))
    c = (u * v).sum(0) / (lu * lv)
    dedc = 0.5 * term.kappa / (1 - c)
    gu = v / (lu * lv) - c * u / lu**2
    gv = u / (lu * lv) - c * v / lv**2
    out = np.zeros_like(x)
    n = x.shape[1]
    for k in range(3):
        out[k] -= np.bincount(term.tp, dedc * gu[k], n) + np.bincount(term.tn, dedc * gv[k], n)
        out[k] += np.bincount(term.tc, dedc * (gu[k] + gv[k]), n)
    return out


def np_forces(x, particle):
    out = np.zeros_like(x)
    for t in particle.terms:
        out += np_bond_forces(x, t) if t.name == "harmonic_bonds" else np_bend_forces(x, t)
    return out


def numpy_step(x, particle, mob, w, amp, dt):
    F = np_forces(x, particle)
    v = apply_numpy(x, F, mob.eta, mob.a, mob.kind)
    v[0] += amp * (1 - x[1] ** 2 / w**2)
    return x + dt * v


def numba_step(x, particle, mob, prof, amp, dt, F, v):
    particle.forces(x, F)
    mob.apply(x, F, v)
    prof.add_velocity(x, amp, v)
    return x + dt * v


def bench(fn, repeat, min_time=0.3):
    fn()
    n = 1
    while True:
        t = time.perf_counter()
        for _ in range(n):
            fn()
        el = time.perf_counter() - t
        if el > min_time:
            break
        n *= 2
    best = el / n
    for _ in range(repeat - 1):
        t = time.perf_counter()
        for _ in range(n):
            fn()
        best = min(best, (time.perf_counter() - t) / n)
    return best


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_step.json"))
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    cases = [
        ("minimal", minimal_model(0.1, 2.0, 60.0), "oseen", 3.0, 40.0, 2e-5),
        ("ring", ring_polymer(0.1, 3.0, 10.0, 50.0, 10), "oseen", 6.0, 30.0, 2e-4),
        ("cloud642_rpy", sphere_network(), "rpy", 20.0, 1.5, 0.05),
    ]
    rng = np.random.default_rng(1)
    results = []
    for name, particle, kind, w, amp, dt in cases:
        x = np.ascontiguousarray(particle.instance() + 0.05 * particle.r0 * rng.normal(size=particle.reference.shape))
        mob = Mobility(kind, 1.0, particle.radius)
        prof = PlanePoiseuille(w)
        F = np.zeros_like(x)
        v = np.zeros_like(x)
        a = numba_step(x, particle, mob, prof, amp, dt, F, v)
        b = numpy_step(x, particle, mob, w, amp, dt)
        agree = float(np.abs(a - b).max() / max(1e-300, np.abs(a - x).max()))
        t_nb = bench(lambda: numba_step(x, particle, mob, prof, amp, dt, F, v), args.repeat)
        t_np = bench(lambda: numpy_step(x, particle, mob, w, amp, dt), args.repeat)
        row = dict(case=name, n_beads=particle.n_beads, mobility=kind, numba_step_s=t_nb, numpy_step_s=t_np,
                   ratio_numpy_over_numba=t_np / t_nb, relative_difference=agree)
        if particle.n_beads > 100:
            t_mob = bench(lambda: mob.apply(x, F, v), args.repeat)
            t_mob_np = bench(lambda: apply_numpy(x, F, mob.eta, mob.a, kind), args.repeat)
            row.update(mobility_product_numba_s=t_mob, mobility_product_numpy_s=t_mob_np,
                       mobility_ratio=t_mob_np / t_mob, pair_interactions_per_s=particle.n_beads**2 / t_mob)
        results.append(row)
        print(f"{name:14s} N={particle.n_beads:4d} {kind:6s} numba {t_nb * 1e6:9.2f} us/step   numpy "
              f"{t_np * 1e6:9.2f} us/step   numpy/numba = {t_np / t_nb:6.2f}   (max rel. diff {agree:.1e})")
        if "mobility_product_numba_s" in row:
            print(f"{'':14s} RPY product alone: numba {row['mobility_product_numba_s'] * 1e3:.3f} ms, numpy "
                  f"{row['mobility_product_numpy_s'] * 1e3:.3f} ms, ratio {row['mobility_ratio']:.1f}")
    meta = dict(softprop=softprop.__version__, python=platform.python_version(), machine=platform.machine(),
                processor=platform.processor(), numpy=np.__version__,
                numba_threading_layer=__import__("os").environ.get("NUMBA_THREADING_LAYER"))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(dict(meta=meta, results=results), indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
