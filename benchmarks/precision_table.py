"""Streaming pattern and floating-point precision of the walled lattice on one quick RBC point: the step per
period, v/u~ and Delta y against the pull/double run, with the wall time (issue: roofline kernel, item 5).

The point: the quick preset's groups (C1 = 0.115, chi = 0.375, T1 = 10 t_R, 162 nodes) at tau = 2 with TRT walls
(the recommended cheap setting, docs/lbm.md), so that each run takes a minute or two.

    python -m benchmarks.precision_table [--periods 2] [--subdivisions 2]
                                         [--out benchmarks/results/precision_table.json]
"""
from __future__ import annotations

import argparse
import json
import platform
import tempfile
from pathlib import Path

from softprop.api import run
from softprop.config import resolve_rbc_lbm
from softprop.config.lattice import groups_of

CASES = [("pull", "double"), ("aa", "double"), ("pull", "single"), ("aa", "single")]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--periods", type=int, default=2)
    ap.add_argument("--subdivisions", type=int, default=2)
    ap.add_argument("--out", default="benchmarks/results/precision_table.json")
    args = ap.parse_args()
    g = groups_of(resolve_rbc_lbm({"preset": "quick"}))
    rows = []
    for streaming, precision in CASES:
        params = {"preset": "quick", "periods": args.periods, "tau": 2.0, "collision": "trt", "C1": g["C1"],
                  "subdivisions": args.subdivisions, "streaming": streaming, "precision": precision}
        with tempfile.TemporaryDirectory() as scratch:
            r = run("rbc", params, out_dir=scratch)
        d0 = 2 * resolve_rbc_lbm(params).r0
        rows.append({"streaming": streaming, "precision": precision, "dx_over_d0": [d / d0 for d in r["dx"]],
                     "v_over_u": r["v_over_u"], "dy_over_d0": r["dy_over_d0"], "steps": r["steps"],
                     "wall_s": r["wall_s"], "mlups": r["mlups"]})
        ref = rows[0]
        rel = [abs(a - b) / abs(b) for a, b in zip(rows[-1]["dx_over_d0"], ref["dx_over_d0"])]
        rows[-1]["dx_rel_diff_vs_pull_double"] = rel
        rows[-1]["v_abs_diff_vs_pull_double"] = max(abs(a - b) for a, b in zip(rows[-1]["v_over_u"], ref["v_over_u"]))
        print(f"{streaming:4s} {precision:6s}: dx/d0 {', '.join(f'{d:+.6g}' for d in rows[-1]['dx_over_d0'])}  "
              f"(rel. diff {', '.join(f'{e:.1e}' for e in rel)}), v/u~ {', '.join(f'{v:.6f}' for v in r['v_over_u'])}, "
              f"{r['wall_s']:.0f} s, {r['mlups']:.1f} MLUPS", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"rows": rows, "python": platform.python_version(), "groups": g}, indent=1))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
