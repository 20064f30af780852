"""Fig. 3: net step Delta x / d0 against the forward capillary number C1 at A = 2.

Capsule, ring and MM simulations (Stokesian, unbounded, paper parameters but u1) and the MM theory
(exact quasi-static v_p T / d0, the expansion, and the paper's printed eq. 7).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from softprop.experiments.common import point, save, series_axes, u1_for_C1
from softprop.theory.minimal import MMParams, all_forms

CAPTION = ("Propulsion step Delta x as a function of the capillary number of the forward flow section, C1, "
           "for different particles in unbounded flows (A = 2), in units of the initial diameters d0.")


def run(params: dict | None = None) -> dict:
    params = dict(params or {})
    preset = "quick" if params.get("quick", True) else "full"
    A = float(params.get("A", 2.0))
    grids = params.get("C1") or {
        "minimal": [0.1, 0.25, 0.5, 0.75, 1.0],
        "ring": [0.1, 0.25, 0.5, 0.75, 1.0],
        "capsule": [0.25, 0.5, 0.75, 1.0] if preset == "quick" else [0.25, 0.5, 0.75, 1.0, 1.25],
    }
    res = {"figure": "fig3", "preset": preset, "A": A, "caption": CAPTION, "series": {}}
    for model, Cs in grids.items():
        pts = []
        for C1 in Cs:
            u1 = u1_for_C1(model, C1, preset)
            p = point(model, dict(u1=u1, A=A), preset)
            pts.append(p)
        res["series"][model] = pts
    base = MMParams(A=A)
    th = []
    for C1 in np.linspace(0.02, 1.0, 50):
        u1 = C1 * base.w**2 / (2 * base.b * base.t_R)
        f = all_forms(MMParams(u1=u1, A=A))
        th.append({"C1": f["C1"], "quasistatic": f["dx_over_d0_quasistatic"], "expansion": f["dx_over_d0_expansion"],
                   "printed": f["dx_over_d0_printed"]})
    res["theory_minimal"] = th
    return res


def plot(res: dict, out_dir) -> list[Path]:
    fig, ax = series_axes(res, "C1")
    th = res["theory_minimal"]
    C = [t["C1"] for t in th]
    ax.plot(C, [t["quasistatic"] for t in th], color="tab:orange", label="MM theory, quasi-static")
    ax.plot(C, [t["expansion"] for t in th], color="tab:orange", ls=":", label="MM theory, expansion")
    ax.set_xlabel(r"$C_1$")
    ax.set_title(f"A = {res['A']:g} ({res['preset']} preset)", fontsize=9)
    ax.legend(fontsize=7)
    return save(fig, out_dir, "fig3")
