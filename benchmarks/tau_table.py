"""How the walled-channel RBC observables depend on tau at fixed dimensionless groups (issue: lattice units).

Runs the quick preset's groups (C1, chi, Re, T1/t_R, moduli ratios, box) at several tau with TRT walls (and BGK at
tau = 1 for reference) and prints/writes v/u~, Delta y/d0 and Delta x/d0 per period with the wall time.

    python benchmarks/tau_table.py --periods 2 --out benchmarks/results/tau_table.json
    python -m benchmarks.tau_table --capsule     # the capsule in steady Poiseuille flow at fixed C and t_R/(w^2/nu)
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
from softprop.config.lattice import groups_of


def capsule_rows(taus, t_R_steps_tau1=2400.0, C=0.5):
    """The capsule (162 nodes, r0 = 5, 32^3 box, chi = 0.31) in steady walled Poiseuille flow at fixed C and fixed
    t_R in viscous units (t_R in steps scales as 1/nu), BGK at tau = 1 and TRT at each tau: v/u~ and Delta y/d0
    after 6 t_R, beside the Stokesian value of the same capsule."""
    from softprop.apps.experiments.validation import capsule_lbm_vs_stokes
    from softprop.config.lattice import lattice_viscosity

    rows = []
    nu1 = lattice_viscosity(1.0)
    for coll, tau in [("bgk", 1.0)] + [("trt", t) for t in taus]:
        t_R = t_R_steps_tau1 * nu1 / lattice_viscosity(tau)
        t0 = time.perf_counter()
        try:
            r = capsule_lbm_vs_stokes(C=C, ny=32, Sx=32, Sz=32, t_R_steps=t_R, relax=6.0, subdivisions=2, r0=5.0,
                                      tau=tau, collision=coll)
        except SimulationError as e:
            rows.append({"collision": coll, "tau": tau, "failed": str(e)})
            print(f"capsule {coll} tau={tau:g}: failed: {e}", flush=True)
            continue
        rows.append({"collision": coll, "tau": tau, "t_R_steps": t_R, "u": r["u"], "lbm": r["lbm"],
                     "stokes": r["stokes"], "wall_s": time.perf_counter() - t0})
        print(f"capsule {coll} tau={tau:g}: t_R = {t_R:.0f} steps, u = {r['u']:.3g}: v/u~ {r['lbm']['v_over_u']:.5f} "
              f"(Stokes {r['stokes']['v_over_u']:.5f}), dy/d0 {r['lbm']['dy_over_d0']:.4f} "
              f"(Stokes {r['stokes']['dy_over_d0']:.4f}), {rows[-1]['wall_s']:.0f} s", flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--periods", type=int, default=2)
    ap.add_argument("--taus", default="1,2,3.5")
    ap.add_argument("--capsule", action="store_true", help="the capsule table instead of the RBC one")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    if args.capsule:
        rows = capsule_rows([float(t) for t in args.taus.split(",")])
        out = Path(args.out or "benchmarks/results/tau_table_capsule.json")
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps({"python": platform.python_version(), "rows": rows}, indent=1))
        return
    args.out = args.out or "benchmarks/results/tau_table.json"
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
