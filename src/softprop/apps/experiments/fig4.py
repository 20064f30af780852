"""Fig. 4: net step Delta x / d0 against the asymmetry A (T1 and u1 fixed, T2 = A T1, u2 = -u1/A)."""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from softprop.apps.experiments.common import check, legend_outside, run_figure, save, series_axes, u1_for_C1
from softprop.core.points import model_point
from softprop.theory.minimal import MMParams, all_forms

#: figure-level parameters of [fig4] (kind per key; see softprop.apps.reproduce.check_figure_params)
PARAMS = {"A": "float_list", "capsule_C1": "float"}

CAPTION = ("Propulsion step Delta x in units of the initial particle diameter d0 as a function of the asymmetry "
           "of the oscillating flow, A, for the same particles as in Fig. 3.")


def _setup(params: dict):
    preset = "quick" if params.get("quick", True) else "full"
    As = params.get("A") or ([1.0, 2.0, 3.0, 4.0, 5.0] if preset == "quick" else [1, 1.5, 2, 3, 4, 5, 6])
    return preset, [float(A) for A in As]


MODELS = ("minimal", "ring", "capsule")


def points(params: dict) -> list:
    preset, As = _setup(params)
    # the capsule runs at C1 = 0.98 (Fig. 2's C'), where its dynamics is periodic; at the parameter list's
    # u1 = 1.5 (C1 = 1.65 by eq. 5) it breaks the mirror symmetry (docs/membranes.md)
    cap_u1 = u1_for_C1("capsule", float(params.get("capsule_C1", 0.98)), preset)
    return [model_point(model, dict(A=A, **({"u1": cap_u1} if model == "capsule" else {})), preset, "fig4",
                         f"{model} A={A:g}")
            for model in MODELS for A in As]


def assemble(params: dict, results: list) -> dict:
    preset, As = _setup(params)
    res = {"figure": "fig4", "preset": preset, "caption": CAPTION, "series": {}}
    it = iter(results)
    for model in MODELS:
        res["series"][model] = [r for r in (next(it) for _ in As) if r is not None]
    res["theory_minimal"] = [{"A": float(A), **{k: all_forms(MMParams(A=float(A)))[f"dx_over_d0_{k}"]
                                                 for k in ("quasistatic", "expansion", "printed")}}
                             for A in np.linspace(1.0, max(As), 40)]
    return res


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


def checks(res: dict) -> list:
    out = []
    for model in MODELS:
        pts = res["series"].get(model, [])
        one = [p for p in pts if p["A"] == 1.0]
        big = [p for p in pts if p["A"] > 1.0]
        if one:
            # start-up transient and fast-forward budget (1e-4 d0 per section) bound the A = 1 step
            d = one[0]["dx_over_d0"]
            out.append(check(f"{model}: A = 1 (symmetric flow) gives no net step", f"{d:+.2e}", abs(d) < 5e-4))
        if len(big) >= 2:
            dx = [abs(p["dx_over_d0"]) for p in big]
            out.append(check(f"{model}: |Delta x| grows with A", ", ".join(f"{p['A']:g}: {p['dx_over_d0']:+.4g}"
                                                                          for p in big),
                             bool(dx[-1] > dx[0])))
    return out


def plot(res: dict, out_dir) -> list[Path]:
    fig, ax = series_axes(res, "A")
    th = res["theory_minimal"]
    ax.plot([t["A"] for t in th], [t["quasistatic"] for t in th], color="tab:orange", label="MM theory, quasi-static")
    ax.set_xlabel("A")
    legend_outside(ax)
    return save(fig, out_dir, "fig4")
