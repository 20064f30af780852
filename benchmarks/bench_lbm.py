"""MLUPS of the D3Q19 Guo channel step (lbmpy-generated kernel) beside the machine's memory roofline,
measured in the same run: STREAM-like triad bandwidth / 304 B per node update (double precision:
19 PDFs read + 19 written; the force and velocity fields add to the real traffic).

    python benchmarks/bench_lbm.py [--shape 128 47 128] [--steps 20] [--out FILE]
"""
from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np


def triad_bandwidth(n=40_000_000, repeat=5) -> float:
    """STREAM triad a = b + s c (one fused numba loop, one thread) on arrays far larger than the caches;
    bytes counted as STREAM does (3 x 8 B per element, write-allocate traffic not counted), the same
    convention as the 304 B per lattice update."""
    import numba

    @numba.njit(fastmath=True)
    def triad(a, b, c, s):
        for i in range(a.size):
            a[i] = b[i] + s * c[i]

    b = np.random.rand(n)
    c = np.random.rand(n)
    a = np.empty_like(b)
    triad(a, b, c, 1.5)
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        triad(a, b, c, 1.5)
        best = min(best, time.perf_counter() - t)
    return 3 * 8 * n / best


def main():
    from softprop.lbm.channel import Channel, ChannelConfig, poiseuille_force

    ap = argparse.ArgumentParser()
    ap.add_argument("--shape", type=int, nargs=3, default=[128, 47, 128])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "bench_lbm.json"))
    args = ap.parse_args()
    Sx, ny, Sz = args.shape
    cfg = ChannelConfig(Sx=Sx, ny=ny, Sz=Sz)
    t0 = time.perf_counter()
    ch = Channel(cfg)
    build = time.perf_counter() - t0
    ch.set_body_force(poiseuille_force(1e-3, cfg.w, cfg.eta))
    ch.step(2)
    nodes = Sx * ny * Sz
    t = time.perf_counter()
    ch.step(args.steps, check_every=10**9)
    el = time.perf_counter() - t
    mlups = nodes * args.steps / el / 1e6
    # the kernel alone (no boundary handling / periodic copy)
    t = time.perf_counter()
    for _ in range(args.steps):
        ch.dh.run_kernel(ch._update)
    el_k = time.perf_counter() - t
    mlups_k = nodes * args.steps / el_k / 1e6
    # with the immersed-boundary coupling of one 642-node RBC (forces, spreading, interpolation, move)
    from softprop.flows.waveforms import RectangularPulse
    from softprop.core.engines import LatticeEngine
    from softprop.core.loop import run
    from softprop.core.state import DriverOptions
    from softprop.lbm.drive import Drive
    from softprop.lbm.ibm import ImmersedBoundary
    from softprop.particles.rbc import red_blood_cell

    rbc = red_blood_cell(r0=min(9.0, 0.4 * ny))
    ib = ImmersedBoundary(ny)
    wf = RectangularPulse(1.6e-3, 1.0, float(args.steps))
    opts = DriverOptions(samples_per_period=2)
    warm = RectangularPulse(1.6e-3, 1.0, 1.0)
    run(LatticeEngine(rbc, ch, warm, Drive(), ib, origin=(Sx / 2, 0.0, Sz / 2)), warm, 1, opts)
    t = time.perf_counter()
    run(LatticeEngine(rbc, ch, wf, Drive(), ib, origin=(Sx / 2, 0.0, Sz / 2)), wf, 1, opts)
    el_ib = time.perf_counter() - t
    mlups_ib = nodes * 2 * args.steps / el_ib / 1e6
    bw = triad_bandwidth()
    roof = bw / 304 / 1e6
    res = dict(shape=[Sx, ny, Sz], target=ch.target, build_s=build, mlups_step=mlups, mlups_kernel=mlups_k,
               mlups_with_ibm=mlups_ib, fraction_with_ibm=mlups_ib / (bw / 304 / 1e6),
               triad_GBs=bw / 1e9, roofline_mlups=roof, fraction_step=mlups / roof, fraction_kernel=mlups_k / roof,
               python=platform.python_version())
    print(f"D3Q19 Guo {Sx}x{ny}x{Sz} ({ch.target}): full step {mlups:.1f} MLUPS, kernel alone {mlups_k:.1f} MLUPS; "
          f"triad {bw / 1e9:.1f} GB/s -> roofline {roof:.1f} MLUPS: {100 * mlups / roof:.0f}% (step), "
          f"{100 * mlups_k / roof:.0f}% (kernel); with one 642-node RBC (IB coupling) {mlups_ib:.1f} MLUPS")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
