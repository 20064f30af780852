"""Fig. 1c/d/e: x_c(t) of a red blood cell over three periods at A = 4 in the walled LBM channel, its local
minima and net step Delta x, and the shapes at the end of the forward and backward sections."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from softprop.experiments.common import check, run_figure, save
from softprop.experiments.lbm_point import KEEP, lbm_point

CAPTION = ("c) RBC position x_c(t)/d0 from a lattice-Boltzmann simulation for three asymmetric flow cycles with "
           "A = 4; d) local minima of x_c(t) with the propulsion step Delta x; shapes in the forward and backward "
           "sections.")


def _quick(params: dict) -> bool:
    return bool(params.get("quick", True))


def points(params: dict) -> list:
    vals = {"preset": "quick" if _quick(params) else "paper",
            **{k: v for k, v in params.items() if k not in ("quick", "cache_dir")}}
    return [lbm_point(vals, "fig1", "RBC x_c(t), A = 4")]


def assemble(params: dict, results: list) -> dict:
    r = results[0]
    if r is None:
        return {"figure": "fig1", "caption": CAPTION, "summary": None}
    return {"figure": "fig1", "caption": CAPTION, "summary": {k: r[k] for k in KEEP} | {"u1": r["u1"]},
            **{k: r[k] for k in ("t_over_T", "xc_over_d0", "minima_t_over_T", "minima_over_d0", "shape_forward",
                                 "shape_backward")}}


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


def checks(res: dict) -> list:
    s = res.get("summary")
    if s is None:
        return [check("RBC: Delta x > 0 at A = 4 (Fig. 1c/d)", "point failed", None)]
    v1, v2 = s["v_over_u"]
    steps = ", ".join(f"{d / s['d0']:+.3g}" for d in s["dx"])
    return [check("RBC: Delta x > 0 at A = 4 (Fig. 1c/d)",
                  f"Delta x/d0 per period {steps} "
                  f"(C1 = {s['C1']:.3g}, chi = {s['chi']:.3g})", s["dx_over_d0"] > 0),
            check("v1/u1 > |v2/u2| (the cell lags less in the fast forward section)",
                  f"{v1:.4f} vs {v2:.4f}", v1 > v2)]


def plot(res: dict, out_dir) -> list[Path]:
    from softprop.experiments.common import subplots

    s = res["summary"]
    fig, ax = subplots(1, 3, figsize=(12, 3.6))
    ax[0].plot(res["t_over_T"], res["xc_over_d0"], "k-", lw=0.8)
    ax[0].plot(res["minima_t_over_T"], res["minima_over_d0"], "o", color="tab:blue", ms=4)
    ax[0].set_xlabel("t / T")
    ax[0].set_ylabel(r"$x_c / d_0$")
    ax[0].set_title(f"C1 = {s['C1']:.3g}, chi = {s['chi']:.2f}, A = {s['params']['A']:g}", fontsize=9)
    ax[1].plot(np.concatenate([[0.0], res["minima_t_over_T"]]), np.concatenate([[0.0], res["minima_over_d0"]]),
               "o-", color="tab:blue")
    ax[1].set_xlabel("t / T")
    ax[1].set_ylabel(r"minima of $x_c / d_0$")
    ax[1].set_title(rf"$\Delta x / d_0$ = {s['dx_over_d0']:.3g} (last period)", fontsize=9)
    for key, c, lab in (("shape_forward", "tab:purple", "forward"), ("shape_backward", "tab:orange", "backward")):
        x = np.asarray(res[key])
        ax[2].plot((x[0] - x[0].mean()) / s["d0"], x[1] / s["d0"], ".", ms=2, color=c, label=lab)
    ax[2].set_aspect("equal")
    ax[2].set_xlabel(r"$(x - x_c)/d_0$")
    ax[2].set_ylabel(r"$y / d_0$")
    ax[2].legend(fontsize=8)
    return save(fig, out_dir, "fig1")
