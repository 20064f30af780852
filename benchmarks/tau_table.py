"""How the walled-channel RBC observables depend on tau at fixed dimensionless groups (issue: lattice units).

Runs the quick preset's groups (C1, chi, Re, T1/t_R, moduli ratios, box) at several tau with TRT walls (and BGK at
tau = 1 for reference) and prints/writes v/u~, Delta y/d0 and Delta x/d0 per period with the wall time.

    python benchmarks/tau_table.py --periods 2 --out benchmarks/results/tau_table.json
"""
from __future__ import annotations

import argparse
import json
import platform
import tempfile
import time
from pathlib import Path

from softprop.api import run
from softprop.config import resolve_rbc_lbm
from softprop.errors import SimulationError
from softprop.lattice import groups_of


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--periods", type=int, default=2)
    ap.add_argument("--taus", default="1,2,3.5")
    ap.add_argument("--out", default="benchmarks/results/tau_table.json")
    args = ap.parse_args()
    g = groups_of(resolve_rbc_lbm({"preset": "quick"}))
    rows = []
    cases = [("bgk", 1.0)] + [("trt", float(t)) for t in args.taus.split(",")]
    for coll, tau in cases:
        params = {"preset": "quick", "periods": args.periods, "tau": tau, "collision": coll, "C1": g["C1"]}
        t0 = time.perf_counter()
        try:
            # in a scratch folder: a failed run writes its last good state there, not into the working directory
            with tempfile.TemporaryDirectory() as scratch:
                r = run("rbc", params, out_dir=scratch)
        except SimulationError as e:  # a tau the explicit membrane coupling cannot take: a result too
            rows.append({"collision": coll, "tau": tau, "failed": str(e), "wall_s": time.perf_counter() - t0})
            print(f"{coll} tau={tau:g}: failed: {e}", flush=True)
            continue
        rows.append({"collision": coll, "tau": tau, "T1": r["params"]["T1"], "u1": r["params"]["u1"],
                     "dx_over_d0": [d / r.d0 for d in r["dx"]], "v_over_u": r["v_over_u"],
                     "dy_over_d0": r["dy_over_d0"], "wall_s": time.perf_counter() - t0, "mlups": r["mlups"],
                     "groups": r["lattice"]["groups"]})
        x = rows[-1]
        print(f"{coll} tau={tau:g}: T1={x['T1']} steps, dx/d0 per period "
              + ", ".join(f"{d:+.5f}" for d in x["dx_over_d0"])
              + f", v/u~ {x['v_over_u'][0]:.5f} / {x['v_over_u'][1]:.5f}, dy/d0 {x['dy_over_d0'][0]:.4f}, "
                f"wall {x['wall_s']:.0f} s", flush=True)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"python": platform.python_version(), "groups": g, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
