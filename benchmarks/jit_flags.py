"""The lattice kernels' compiler flags: softprop's ``-O3`` against pystencils' default ``-Ofast``, same process
layout (each variant in its own subprocess, alternating, so that neither inherits the other's floating-point
state). Per variant: the best time of a fluid step of the half-preset lattice (64x24x64, TRT, aa) and whether
subnormal numbers survive loading the kernels (``-Ofast`` links gcc's crtfastmath.o, which sets flush-to-zero
for the whole process).

    python -m benchmarks.jit_flags [--rounds 3] [--out benchmarks/results/jit_flags.json]
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import json, sys, time
import numpy as np
import softprop.lbm.channel as C
variant, precision = sys.argv[1], sys.argv[2]
if variant == "Ofast":  # pystencils' default JIT
    from pystencils.jit import CpuJit
    C.cpu_jit = lambda: CpuJit(objcache=C.codegen_cache_dir())
tiny = sys.float_info.min
ch = C.Channel(C.ChannelConfig(Sx=64, ny=24, Sz=64, tau=1.0, collision="trt", streaming="aa", precision=precision))
for _ in range(20):
    ch.step()
times = []
for _ in range(5):
    t = time.perf_counter()
    for _ in range(200):
        ch.step()
    times.append((time.perf_counter() - t) / 200)
print(json.dumps({"variant": variant, "precision": precision, "best_s": min(times), "median_s": float(np.median(times)),
                  "subnormals_survive": bool(np.float64(tiny) / 4.0 > 0.0)}))
"""


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--out", default="benchmarks/results/jit_flags.json")
    args = ap.parse_args()
    rows = []
    for precision in ("single", "double"):
        for _ in range(args.rounds):
            for variant in ("O3", "Ofast"):
                p = subprocess.run([sys.executable, "-c", CHILD, variant, precision], capture_output=True, text=True,
                                   check=True)
                rows.append(json.loads(p.stdout.strip().splitlines()[-1]))
                r = rows[-1]
                print(f"{precision:6s} {variant:5s} best {1e3 * r['best_s']:.3f} ms/step, median "
                      f"{1e3 * r['median_s']:.3f}; subnormals survive: {r['subnormals_survive']}", flush=True)
    summary = {}
    for precision in ("single", "double"):
        best = {v: min(r["best_s"] for r in rows if r["variant"] == v and r["precision"] == precision)
                for v in ("O3", "Ofast")}
        summary[precision] = {"best_O3_s": best["O3"], "best_Ofast_s": best["Ofast"],
                              "ratio_O3_over_Ofast": best["O3"] / best["Ofast"]}
        print(f"{precision}: -O3 / -Ofast = {best['O3'] / best['Ofast']:.3f} (best of {args.rounds} rounds)")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "summary": summary}, indent=1))


if __name__ == "__main__":
    main()
