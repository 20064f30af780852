"""Does the lattice fast-forward fire on a real walled-RBC run, and what does it cost in accuracy?

Runs the same point twice, without and with ``fast_forward = tol``, and prints/writes the skipped fraction,
Delta x/d0 per period of both and the relative error of the last period's step.

    python benchmarks/ff_lattice.py --tol 1e-4 --set preset=quick --set T1_over_tR=87 --set tau=3.5 \\
        --set collision=trt --out benchmarks/results/ff_lattice.json
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from softprop.api import run
from softprop.config import parse_set


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--out", default="benchmarks/results/ff_lattice.json")
    args = ap.parse_args()
    params = parse_set(args.sets)
    rows = {}
    for name, tol in (("off", 0.0), ("on", args.tol)):
        t0 = time.perf_counter()
        with tempfile.TemporaryDirectory() as scratch:  # a failed run's last good state goes there
            r = run("rbc", {**params, "fast_forward": tol}, out_dir=scratch)
        rows[name] = {"dx_over_d0": [d / r.d0 for d in r["dx"]], "fast_forward": r["fast_forward"],
                      "steps": r["steps"], "wall_s": time.perf_counter() - t0, "lattice": r["lattice"],
                      "params": r["params"]}
        print(name, f"tol={tol:g}: dx/d0 " + ", ".join(f"{d:+.6f}" for d in rows[name]["dx_over_d0"])
              + f", skipped {100 * r['fast_forward']['skipped_time_fraction']:.1f}% of the time, steps "
                f"{r['steps']}, wall {rows[name]['wall_s']:.0f} s", flush=True)
    a, b = rows["off"]["dx_over_d0"][-1], rows["on"]["dx_over_d0"][-1]
    rows["relative_error_last_period"] = abs(b - a) / abs(a) if a else None
    print(f"relative error of the last period's step: {rows['relative_error_last_period']:.3g}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
