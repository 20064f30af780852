"""Cost of one evaluation of the free-space single layer (hydro/bim.py) at the nodes, numba against plain numpy
in the same process, and its parts.

    python -m benchmarks.bim [--subdivisions 3 4 5] [--repeat 3] [--numpy-max 10242] [--out FILE]

Per icosphere level (642 / 2562 / 10242 nodes): the best of ``repeat`` evaluations of SingleLayer (numba, all
threads numba has and one thread), of :func:`~softprop.hydro.bim.single_layer_numpy` (the same quadrature,
vectorised numpy: one run, skipped above ``--numpy-max`` nodes), the ratio numpy / numba, the Neo-Hookean
capsule's membrane forces at the same mesh (the other part of a right-hand side) and the maximum difference of
the two single-layer versions. Writes JSON (default benchmarks/results/bim.json) and prints a table.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time

import numba
import numpy as np

from benchmarks.common import best_of




def row(s: int, repeat: int, numpy_max: int) -> dict:
    from softprop.hydro.bim import SingleLayer, single_layer_numpy, sphere_mesh
    from softprop.models.particles.capsule import capsule, edge_for_radius

    x, f = sphere_mesh(s)
    n = x.shape[1]
    rng = np.random.default_rng(0)
    dens = np.vstack([x[1] * x[2], x[0] ** 2, np.sin(2 * x[0])]) + 0.1 * rng.standard_normal(x.shape)
    op = SingleLayer(f)
    u = op(x, dens)
    threads = numba.get_num_threads()
    t_nb = best_of(lambda: op(x, dens), repeat)
    numba.set_num_threads(1)
    try:
        t_nb1 = best_of(lambda: op(x, dens), max(1, repeat - 1))
    finally:
        numba.set_num_threads(threads)
    p = capsule(a=0.2, b=edge_for_radius(1.0, s), kS=1.0, kB=0.0, kV=0.0, subdivisions=s)
    xc = p.instance() * 1.05
    t_forces = best_of(lambda: p.forces(xc), repeat)
    out = {"subdivisions": s, "nodes": n, "faces": int(f.shape[0]), "numba_threads": threads,
           "numba_s": t_nb, "numba_1thread_s": t_nb1, "membrane_forces_s": t_forces,
           "far_points_per_target": int(f.shape[0] * op.far[1].size)}
    if n <= numpy_max:
        t = time.perf_counter()
        un = single_layer_numpy(op, x, dens)
        out["numpy_s"] = time.perf_counter() - t
        out["numpy_over_numba"] = out["numpy_s"] / t_nb
        out["numpy_over_numba_1thread"] = out["numpy_s"] / t_nb1
        out["max_rel_difference"] = float(np.abs(un - u).max() / np.abs(u).max())
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subdivisions", type=int, nargs="+", default=[3, 4, 5])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--numpy-max", type=int, default=10242)
    ap.add_argument("--out", default=os.path.join("benchmarks", "results", "bim.json"))
    a = ap.parse_args(argv)
    rows = []
    print(f"{'nodes':>6} {'numba s':>9} {'1 thread':>9} {'numpy s':>9} {'np/nb':>7} {'np/nb1':>7} {'forces s':>9}")
    for s in a.subdivisions:
        r = row(s, a.repeat, a.numpy_max)
        rows.append(r)
        print(f"{r['nodes']:6d} {r['numba_s']:9.4f} {r['numba_1thread_s']:9.4f} {r.get('numpy_s', np.nan):9.3f} "
              f"{r.get('numpy_over_numba', np.nan):7.1f} {r.get('numpy_over_numba_1thread', np.nan):7.1f} "
              f"{r['membrane_forces_s']:9.5f}", flush=True)
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as fh:
        json.dump({"machine": platform.processor() or platform.machine(), "cpus": os.cpu_count(),
                   "load_average_1min": os.getloadavg()[0], "rows": rows}, fh, indent=1)
    print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
