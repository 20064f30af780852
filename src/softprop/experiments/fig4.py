"""Fig. 4: net step Delta x / d0 against the asymmetry A (T1 and u1 fixed, T2 = A T1, u2 = -u1/A)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from softprop.experiments.common import point, save, series_axes, u1_for_C1
from softprop.theory.minimal import MMParams, all_forms

CAPTION = ("Propulsion step Delta x in units of the initial particle diameter d0 as a function of the asymmetry "
           "of the oscillating flow, A, for the same particles as in Fig. 3.")


def run(params: dict | None = None) -> dict:
    params = dict(params or {})
    preset = "quick" if params.get("quick", True) else "full"
    As = params.get("A") or ([1.0, 2.0, 3.0, 4.0, 5.0] if preset == "quick" else [1, 1.5, 2, 3, 4, 5, 6])
    res = {"figure": "fig4", "preset": preset, "caption": CAPTION, "series": {}}
    # the capsule runs at C1 = 0.98 (Fig. 2's C'), where its dynamics is periodic; at the parameter list's
    # u1 = 1.5 (C1 = 1.65 by eq. 5) it breaks the mirror symmetry (docs/membranes.md)
    cap_u1 = u1_for_C1("capsule", float(params.get("capsule_C1", 0.98)), preset)
    for model in ("minimal", "ring", "capsule"):
        extra = {"u1": cap_u1} if model == "capsule" else {}
        res["series"][model] = [point(model, dict(A=float(A), **extra), preset) for A in As]
    res["theory_minimal"] = [{"A": float(A), **{k: all_forms(MMParams(A=float(A)))[f"dx_over_d0_{k}"]
                                                 for k in ("quasistatic", "expansion", "printed")}}
                             for A in np.linspace(1.0, max(As), 40)]
    return res


def plot(res: dict, out_dir) -> list[Path]:
    fig, ax = series_axes(res, "A")
    th = res["theory_minimal"]
    ax.plot([t["A"] for t in th], [t["quasistatic"] for t in th], color="tab:orange", label="MM theory, quasi-static")
    ax.set_xlabel("A")
    ax.legend(fontsize=7)
    return save(fig, out_dir, "fig4")
