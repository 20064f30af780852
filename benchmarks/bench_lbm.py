"""MLUPS of the D3Q19 Guo channel step (lbmpy-generated kernel) beside the machine's memory roofline,
measured in the same run: STREAM-like triad bandwidth / bytes per node update of the pattern
(``Channel.bytes_per_node``: 19 PDFs read + 19 written, force read, velocity and density written: 360 B in
double, 180 B in single precision; write-allocate not counted, as in STREAM). One row per streaming pattern x
precision asked for; the full step, the bare kernel, and the step coupled to one 642-node RBC.

    python -m benchmarks.bench_lbm [--shape 128 47 128] [--steps 20] [--streaming pull aa]
                                   [--precision double single] [--threads 1] [--backend cpu|gpu] [--out FILE]

With ``--backend gpu`` the fields live on the device and the baseline is the device's own copy bandwidth
(a cupy device-to-device copy of 1 GiB in the same run, read + write counted), the roofline that bandwidth /
bytes per node.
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


def device_copy_bandwidth(nbytes=1 << 30, repeat=5) -> float:
    """Bytes per second of a device-to-device copy (cupy; read + write counted), best of ``repeat``."""
    import cupy

    a = cupy.ones(nbytes // 8, dtype=cupy.float64)
    b = cupy.empty_like(a)
    b[...] = a
    best = np.inf
    for _ in range(repeat):
        start, end = cupy.cuda.Event(), cupy.cuda.Event()
        start.record()
        b[...] = a
        end.record()
        end.synchronize()
        best = min(best, cupy.cuda.get_elapsed_time(start, end) / 1e3)
    return 2 * a.nbytes / best


def measure(shape, steps, streaming, precision, threads, bw, target="cpu"):
    """One row: full step, bare kernel and coupled step MLUPS of one channel layout, against the roofline."""
    from softprop.config import resolve_rbc_lbm
    from softprop.engines.lbm import measure_mlups
    from softprop.lbm.channel import Channel, ChannelConfig, poiseuille_force

    Sx, ny, Sz = shape
    cfg = ChannelConfig(Sx=Sx, ny=ny, Sz=Sz, streaming=streaming, precision=precision, threads=threads,
                        target=target)
    t0 = time.perf_counter()
    ch = Channel(cfg)
    build = time.perf_counter() - t0
    ch.set_body_force(poiseuille_force(1e-3, cfg.w, cfg.eta))
    ch.step(2)
    ch.synchronize()
    nodes = Sx * ny * Sz
    t = time.perf_counter()
    ch.step(steps, check_every=10**9)
    ch.synchronize()
    mlups = nodes * steps / (time.perf_counter() - t) / 1e6
    mlups_k = nodes * steps / ch.kernel_seconds(steps) / 1e6
    # with the immersed-boundary coupling of one 642-node RBC (forces, spreading, interpolation, move): the
    # lattice engine as a run builds it (engines.lbm.make), the paper's cell at r0 = min(9, 0.4 ny), its steps
    # timed by the engine's own measurement (engines.lbm.measure_mlups: the coupled step without the run loop's
    # sampling; since 2026-12-24, before which a core.loop.run period was timed). The bare channel goes first:
    # two full lattices at once would double the memory of a large or GPU shape
    del ch
    run_cfg = resolve_rbc_lbm({"Sx": Sx, "ny": ny, "Sz": Sz, "r0": min(9.0, 0.4 * ny), "streaming": streaming,
                               "precision": precision, "backend": target})
    mlups_ib = measure_mlups(run_cfg, steps, threads=threads)
    B = ch.bytes_per_node
    roof = bw / B / 1e6
    row = dict(shape=list(shape), streaming=streaming, precision=precision, threads=threads, target=ch.target,
               build_s=build, bytes_per_node=B, roofline_mlups=roof, mlups_step=mlups, mlups_kernel=mlups_k,
               mlups_with_ibm=mlups_ib, fraction_step=mlups / roof, fraction_kernel=mlups_k / roof,
               fraction_with_ibm=mlups_ib / roof)
    print(f"{streaming:4s} {precision:6s} x{threads}: step {mlups:6.1f}, kernel {mlups_k:6.1f}, with 642-node RBC "
          f"{mlups_ib:6.1f} MLUPS; roofline {roof:.1f} ({B} B/node): {100 * mlups / roof:.0f}% / "
          f"{100 * mlups_k / roof:.0f}% / {100 * mlups_ib / roof:.0f}%", flush=True)
    return row


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--shape", type=int, nargs=3, default=[128, 47, 128])
    ap.add_argument("--steps", type=int, default=20)
    ap.add_argument("--streaming", nargs="+", default=["pull", "aa"], choices=["pull", "aa"])
    ap.add_argument("--precision", nargs="+", default=["double", "single"], choices=["double", "single"])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--backend", default="cpu", choices=["cpu", "gpu"])
    ap.add_argument("--out", default=None, help="default: benchmarks/results/bench_lbm[_gpu].json")
    args = ap.parse_args()
    gpu = args.backend == "gpu"
    if gpu:
        from softprop.errors import ParameterError
        from softprop.lbm.channel import gpu_array_module

        try:
            gpu_array_module("backend")
        except ParameterError as e:
            raise SystemExit(f"bench_lbm: {e}") from None
        bw = device_copy_bandwidth()
        what = f"device copy {bw / 1e9:.0f} GB/s (read + write)"
    else:
        bw = triad_bandwidth()
        what = f"STREAM triad {bw / 1e9:.1f} GB/s (one thread)"
    print(f"D3Q19 Guo {'x'.join(map(str, args.shape))}; {what}")
    rows = [measure(tuple(args.shape), args.steps, s, p, 1 if gpu else args.threads, bw, args.backend)
            for s in args.streaming for p in args.precision]
    base = rows[0]["mlups_with_ibm"]
    for r in rows:
        r["speedup_with_ibm_over_first"] = r["mlups_with_ibm"] / base
    res = dict(backend=args.backend, baseline="device_copy" if gpu else "triad", baseline_GBs=bw / 1e9,
               triad_GBs=None if gpu else bw / 1e9, rows=rows, python=platform.python_version(),
               machine=platform.machine())
    if gpu:
        import cupy

        res["device"] = cupy.cuda.runtime.getDeviceProperties(0)["name"].decode()
    out = Path(args.out or Path(__file__).parent / "results" / f"bench_lbm{'_gpu' if gpu else ''}.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
