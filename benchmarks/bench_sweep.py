"""Overhead of the sweep machinery: the same points run as plain calls, through ``run_points`` in-process (hashing,
cache writes), and on a local Dask cluster (2 worker processes), in the same run. Prints per-point times and the
ratios, writes JSON (default benchmarks/results/bench_sweep.json).

    python -m benchmarks.bench_sweep [--points 16] [--workers 2] [--out FILE]
"""
from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

from softprop.core.points import model_row_flat as point_flat
from softprop.core.sweep import grid_points, run_points

FIXED = {"model": "minimal", "preset": "quick", "integrator": "euler", "periods": 1, "fast_forward": 0.0}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--points", type=int, default=16)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default="benchmarks/results/bench_sweep.json")
    a = ap.parse_args(argv)
    grid = {"u1": [6.0 + i for i in range(a.points)]}
    pts = grid_points("softprop.core.points:model_row_flat", grid, FIXED)
    point_flat(**{**FIXED, "u1": 5.0})  # numba compile outside the timings
    t = time.perf_counter()
    for p in pts:
        point_flat(**p.kwargs)
    plain = time.perf_counter() - t
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        run_points(pts, cache_dir=d, workers=1)
        serial = time.perf_counter() - t
        t = time.perf_counter()
        r = run_points(pts, cache_dir=d, workers=1)
        cached = time.perf_counter() - t
        assert r.cached == len(pts)
    with tempfile.TemporaryDirectory() as d:
        t = time.perf_counter()
        run_points(pts, cache_dir=d, workers=a.workers)
        dask = time.perf_counter() - t
    res = {"points": a.points, "workers": a.workers, "plain_s": plain, "run_points_serial_s": serial,
           "cache_hit_s": cached, "dask_local_s": dask, "serial_over_plain": serial / plain,
           "dask_speedup_over_plain": plain / dask, "cache_hit_per_point_ms": 1e3 * cached / a.points,
           "machine": platform.processor() or platform.machine()}
    for k, v in res.items():
        print(f"{k:28s} {v:.4g}" if isinstance(v, float) else f"{k:28s} {v}")
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))


if __name__ == "__main__":
    main()
