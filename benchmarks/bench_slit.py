"""The slit engine's cost per right-hand-side evaluation, broken down, beside its own roofline and the lattice
engine at the same point.

    python -m benchmarks.bench_slit [--r0 4.5 9] [--precision double single] [--repeat 20] [--lbm] [--out FILE]

Per grid (the ``half`` preset at r0, 642-node RBC at the start shape) and precision: the time of each part of one
evaluation (membrane forces, kernel supports, clear + spread, forward transforms, mode solves, inverse transforms,
interpolation, background) and of the whole :meth:`~softprop.hydro.slit.SlitSystem.velocity`; the baseline is
the same machine's time for the solver's roofline, two full real 2-D FFT passes (forward and inverse) of three
components over the whole grid (``scipy.fft``), measured in the same process. Then the evaluations per period of
heun (80% of its stability limit) and rkc2 (0.25 t_R) at the paper's T1 = 87 t_R, A = 4, and the predicted wall
time per period; with ``--lbm`` the lattice engine's coupled step at the same point (``measure_mlups``) and the
ratio. Writes JSON (default ``bench_slit.json``).
"""
from __future__ import annotations

import argparse
import json
import platform

import numpy as np
import scipy.fft

from benchmarks.common import best_of




def breakdown(cfg, repeat: int) -> dict:
    from softprop.hydro.integrators import INTEGRATORS, RKC2
    from softprop.engines.slit import make

    eng = make(cfg)
    wf = eng.system.waveform
    sysm, solver, ib = eng.system, eng.system.solver, eng.system.ib
    x = eng.initial_positions()
    F = np.zeros_like(x)
    field = solver.field()
    sup = ib.support(x, field.shape)
    j0, j1 = int(sup.start[1].min()), int(sup.start[1].max()) + sup.weights.shape[1]
    ib.spread(sysm.particle.forces(x, F), x, field, support=sup)
    width = sup.weights.shape[1]
    cols = np.unique((sup.start[0][None, :] + np.arange(width)[:, None]) % solver.Sx)
    u = solver.solve_view(field, (j0, j1), cols)
    ny = solver.ny
    parts = {
        "membrane_forces": best_of(lambda: sysm.particle.forces(x, F), repeat),
        "supports": best_of(lambda: ib.support(x, field.shape), repeat),
        "clear_spread": best_of(lambda: (ib.clear(None, field, support=sup), ib.spread(F, x, field, support=sup)),
                                repeat),
        "forward_fft": best_of(lambda: solver.forward(field, j0, j1, cols), repeat),
        "mode_solves": best_of(solver.mode_solve, repeat),
        "inverse_fft": best_of(lambda: solver.inverse(j0, j1, cols), repeat),
        "interpolate": best_of(lambda: ib.interpolate(u, x, support=sup), repeat),
        "background": best_of(lambda: sysm.background(sup, 1.0), repeat),
    }
    total = best_of(lambda: sysm.velocity(x, cfg.u1), repeat)
    full = np.zeros((3, ny, solver.Sx, solver.Sz), solver.real)
    roof = best_of(lambda: scipy.fft.irfftn(scipy.fft.rfftn(full, axes=(2, 3)), s=(solver.Sx, solver.Sz),
                                            axes=(2, 3)), repeat)
    rate = sysm.max_rate(x)
    period_tR = wf.period / cfg.t_R
    heun_dt = 0.8 * INTEGRATORS["heun"].stability / rate / cfg.t_R
    rkc = RKC2.for_rate(0.25 * cfg.t_R, rate)
    evals = {"heun": 2 * np.ceil(period_tR / heun_dt), "rkc2": rkc.stages * np.ceil(period_tR / 0.25)}
    return {"grid": [cfg.Sx, cfg.ny, cfg.Sz], "r0": cfg.r0, "precision": cfg.precision, "nodes": x.shape[1],
            "support_planes": [j0, j1], "parts_s": parts, "evaluation_s": total,
            "fft_roofline_s": roof, "evaluation_over_roofline": total / roof,
            "rate_times_tR": rate * cfg.t_R, "heun_dt_over_tR": heun_dt, "rkc2_stages": rkc.stages,
            "period_over_tR": period_tR, "evaluations_per_period": evals,
            "wall_per_period_s": {k: v * total for k, v in evals.items()}}


def main(argv=None) -> list:
    from softprop.config import resolve_rbc_lbm

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--r0", type=float, nargs="+", default=[4.5, 9.0])
    ap.add_argument("--precision", nargs="+", default=["double", "single"])
    ap.add_argument("--repeat", type=int, default=20)
    ap.add_argument("--lbm", action="store_true", help="also time the lattice engine's coupled step")
    ap.add_argument("--out", default="bench_slit.json")
    a = ap.parse_args(argv)
    rows = []
    for r0 in a.r0:
        for prec in a.precision:
            cfg = resolve_rbc_lbm({"preset": "half", "r0": r0, "engine": "slit", "precision": prec,
                                   "periods": 1})
            row = breakdown(cfg, a.repeat)
            if a.lbm:
                from softprop.engines.lbm import measure_mlups

                lcfg = resolve_rbc_lbm({"preset": "half", "r0": r0, "precision": prec, "periods": 1})
                mlups = measure_mlups(lcfg, steps=20)
                lbm_period = lcfg.Sx * lcfg.ny * lcfg.Sz * lcfg.period / (mlups * 1e6)
                row["lbm"] = {"tau": lcfg.tau, "mlups": mlups, "wall_per_period_s": lbm_period,
                              "ratio_to_slit": {k: lbm_period / v for k, v in row["wall_per_period_s"].items()}}
            rows.append(row)
            p = row["parts_s"]
            print(f"r0 {r0:g} {tuple(row['grid'])} {prec}: evaluation {1e3 * row['evaluation_s']:.2f} ms = "
                  f"{row['evaluation_over_roofline']:.2f} x the full-grid FFT pair ({1e3 * row['fft_roofline_s']:.2f}"
                  f" ms); planes {row['support_planes']}; " + ", ".join(f"{k} {1e3 * v:.2f}" for k, v in p.items()))
            print(f"    rate {row['rate_times_tR']:.1f}/t_R; per period ({row['period_over_tR']:.0f} t_R): "
                  + ", ".join(f"{k} {row['evaluations_per_period'][k]:.0f} evals {v / 60:.1f} min"
                              for k, v in row['wall_per_period_s'].items())
                  + (f"; lbm {row['lbm']['mlups']:.1f} MLUPS {row['lbm']['wall_per_period_s'] / 60:.1f} min "
                     f"(ratio heun {row['lbm']['ratio_to_slit']['heun']:.1f}, rkc2 "
                     f"{row['lbm']['ratio_to_slit']['rkc2']:.1f})" if "lbm" in row else ""))
    with open(a.out, "w") as fh:
        json.dump({"machine": platform.processor() or platform.machine(), "rows": rows}, fh, indent=1)
    return rows


if __name__ == "__main__":
    main()
