"""Fig. 1c/d/e: x_c(t) of a red blood cell over three periods at A = 4 in the walled channel, its local minima and
net step Delta x, and the shapes at the end of the forward and backward sections.

The run is a ``softprop run rbc`` on the walled figures' engine (:func:`softprop.apps.experiments.common.walled_values`:
the slit engine at the paper's groups, r0 = 4.5 quick and r0 = 9 full, unless the table sets ``engine = "lbm"``)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from softprop.apps.experiments.common import check, run_figure, save, walled_label, walled_values
from softprop.core.points import RBC_LBM_KEEP as KEEP, rbc_lbm_point

CAPTION = ("c) RBC position x_c(t)/d0 in the walled channel (the slit Stokes engine unless engine = lbm) for three "
           "asymmetric flow cycles with A = 4; d) local minima of x_c(t) with the propulsion step Delta x; shapes in "
           "the forward and backward sections.")


def points(params: dict) -> list:
    vals = walled_values(params)
    return [rbc_lbm_point(vals, "fig1", f"RBC x_c(t), A = 4 ({vals['engine']})")]


def assemble(params: dict, results: list) -> dict:
    r = results[0]
    if r is None:
        return {"figure": "fig1", "caption": CAPTION, "summary": None}
    return {"figure": "fig1", "caption": CAPTION, "engine": walled_label(r),
            "summary": {k: r[k] for k in KEEP} | {"u1": r["u1"]},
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
    """x_c(t) (start-up period shaded), its minima, and the cell's outlines at the end of the forward and backward
    sections: the mid-plane section and the projected silhouette; plus a 3-D view of both shapes (fig1_3d)."""
    from softprop.apps.experiments.common import draw_mesh_3d, draw_outline, legend_outside, subplots
    from softprop.models.particles.mesh import icosphere

    s = res["summary"]
    d0 = s["d0"]
    faces = icosphere(int(s["params"]["subdivisions"]))[1]
    fig, ax = subplots(1, 4, figsize=(14, 3.8), gridspec_kw={"width_ratios": [1.4, 1.1, 0.75, 1.0]})
    ax[0].axvspan(0.0, 1.0, color="0.92", lw=0, label="start-up period (from the rest shape)")
    ax[0].plot(res["t_over_T"], res["xc_over_d0"], "k-", lw=0.8, label=r"$x_c(t)$")
    ax[0].plot(res["minima_t_over_T"], res["minima_over_d0"], "o", color="tab:blue", ms=4, label="local minima")
    ax[0].set_xlabel("t / T")
    ax[0].set_ylabel(r"$x_c / d_0$")
    ax[0].set_title(f"C1 = {s['C1']:.3g}, chi = {s['chi']:.2f}, A = {s['params']['A']:g} ({walled_label(s)})",
                    fontsize=9)
    ax[0].legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), fontsize=7, frameon=False, ncol=2)
    ax[1].plot(np.concatenate([[0.0], res["minima_t_over_T"]]), np.concatenate([[0.0], res["minima_over_d0"]]),
               "o-", color="tab:blue")
    # the run ends at a minimum that has no later sample to make it local: drawn open, so the last period's step
    # of the title shows as the last segment
    ax[1].plot([res["minima_t_over_T"][-1] if len(res["minima_t_over_T"]) else 0.0, res["t_over_T"][-1]],
               [res["minima_over_d0"][-1] if len(res["minima_over_d0"]) else 0.0, res["xc_over_d0"][-1]], "o--",
               color="tab:blue", mfc="white", label="end of the run")
    ax[1].legend(loc="upper left", fontsize=7, frameon=False)
    ax[1].set_xlabel("t / T")
    ax[1].set_ylabel(r"minima of $x_c / d_0$")
    ax[1].set_title(rf"$\Delta x / d_0$ = {s['dx_over_d0']:.3g} (last period)", fontsize=9)
    shapes = (("shape_forward", "tab:purple", "end of forward section"),
              ("shape_backward", "tab:orange", "end of backward section"))
    for panel, kind, title in ((2, "section", "mid-plane section z = z_c"), (3, "silhouette", "seen along z")):
        for key, c, lab in shapes:
            draw_outline(ax[panel], res[key], faces, d0, kind, color=c, label=lab)
        ax[panel].set_xlabel(r"$(x - x_c)/d_0$")
        ax[panel].set_ylabel(r"$y / d_0$")
        ax[panel].set_title(title, fontsize=9)
    legend_outside(ax[3])
    paths = save(fig, out_dir, "fig1")
    from matplotlib.figure import Figure

    fig3d = Figure(figsize=(8, 3.8))
    for n, (key, c, lab) in enumerate(shapes, start=1):
        a3 = fig3d.add_subplot(1, 2, n, projection="3d")
        draw_mesh_3d(a3, res[key], faces, d0, color=c)
        a3.view_init(elev=25, azim=-60)
        a3.set_title(lab, fontsize=9)
    return paths + save(fig3d, out_dir, "fig1_3d")
