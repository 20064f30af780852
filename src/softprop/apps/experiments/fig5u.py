"""Extension of Fig. 5: the RBC's net step against C1 in the *unbounded* Stokesian flow at the paper's regime
(A = 4, T1 = 2e5 = 87 t_R, the lattice run's moduli and curvature 2w = 47), 642 nodes (full) or 162 (quick).

It separates the two things the walled quick LBM runs mix: the walls (absent here) and the short T1 = 10 t_R of
the quick lattice preset (here the paper's T1/t_R). The Stokesian driver jumps over switches exactly and is cheap
(about a minute per point on the 162-node mesh), so this sweep runs at the paper's T1.
"""
from __future__ import annotations

import sys
from pathlib import Path

from softprop.analysis.observables import membrane_relaxation_time, velocity_for_capillary
from softprop.apps.experiments.common import check, run_figure, save
from softprop.core.points import RBC_STOKES_PRESETS, rbc_stokes_point

CAPTION = ("RBC in the unbounded oscillating Poiseuille flow (Stokesian, RPY; paper's moduli, T1 = 87 t_R, A = 4): "
           "net step per period Delta x / d0 and q = Delta x / (u1 T1) against C1.")

PRESETS = RBC_STOKES_PRESETS
C1_GRID = {"quick": [0.03, 0.06, 0.12, 0.3], "full": [0.015, 0.03, 0.06, 0.12, 0.2, 0.3, 0.5]}


def _values(params: dict, C1: float) -> dict:
    from softprop.config import RunConfig

    preset = "quick" if params.get("quick", True) else "full"
    extra = {k: v for k, v in params.items() if k not in ("quick", "cache_dir", "C1")}
    base = {**PRESETS[preset], **extra}
    cfg = RunConfig.from_flat("rbc_stokes", base)
    p = cfg.particle
    t_R = membrane_relaxation_time(cfg.fluid.eta, p.r0, p.kS)
    return {**base, "u1": velocity_for_capillary(C1, p.r0, t_R, cfg.flow.w)}


def points(params: dict) -> list:
    return [rbc_stokes_point(_values(params, C1), "fig5u", f"RBC unbounded C1={C1:g}")
            for C1 in params.get("C1") or C1_GRID["quick" if params.get("quick", True) else "full"]]


def assemble(params: dict, results: list) -> dict:
    pts = []
    for r in results:
        if r is not None:
            p = r["params"]
            pts.append({**r, "q": r["dx_over_d0"] * r["d0"] / (abs(p["u1"]) * p["T1"])})
    return {"figure": "fig5u", "caption": CAPTION, "points": pts}


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


def checks(res: dict) -> list:
    pts = res["points"]
    if len(pts) < 2:
        return [check("Delta x > 0 for the RBC (Figs. 1, 3 of the paper: RBC and MM progress forward)",
                      "too few points", None)]
    obs = ", ".join(f"{p['C1']:.3g}: {p['dx_over_d0']:+.3g}" for p in pts)
    v = [p["v_over_u"] for p in pts]
    return [check("RBC in unbounded flow: Delta x > 0, growing with C1 (the paper's mechanism)", obs,
                  all(p["dx_over_d0"] > 0 for p in pts) and pts[-1]["dx_over_d0"] > pts[0]["dx_over_d0"]),
            check("v1/u1 > |v2/u2| (narrower and faster in the fast forward section)",
                  ", ".join(f"{a:.4f} vs {b:.4f}" for a, b in v), all(a > b for a, b in v)),
            check("negative Delta x at small C1 (paper's Fig. 5, walled channel)", obs,
                  pts[0]["dx_over_d0"] < 0)]


def plot(res: dict, out_dir) -> list[Path]:
    from softprop.apps.experiments.common import subplots

    fig, ax = subplots(1, 2, figsize=(10, 3.8))
    pts = res["points"]
    C = [p["C1"] for p in pts]
    ax[0].plot(C, [p["dx_over_d0"] for p in pts], "o-", color="tab:red")
    ax[0].axhline(0, color="gray", lw=0.5)
    ax[0].set_xlabel(r"$C_1$")
    ax[0].set_ylabel(r"$\Delta x / d_0$ (last period)")
    ax[0].set_title(f"unbounded, T1 = {pts[0]['T1_over_tR']:.3g} t_R" if pts else "", fontsize=9)
    ax[1].loglog(C, [max(p["q"], 1e-12) for p in pts], "s-", color="tab:red")
    ax[1].set_xlabel(r"$C_1$")
    ax[1].set_ylabel(r"$q = \Delta x / (u_1 T_1)$")
    return save(fig, out_dir, "fig5u")
