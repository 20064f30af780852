"""Fig. 3: net step Delta x / d0 against the forward capillary number C1 at A = 2.

Capsule, ring and MM simulations (Stokesian, unbounded, paper parameters but u1) and the MM theory
(exact quasi-static v_p T / d0, the expansion, and the paper's printed eq. 7).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from softprop.analysis.observables import velocity_for_capillary
from softprop.apps.experiments.common import check, legend_outside, run_figure, save, series_axes, u1_for_C1
from softprop.core.points import model_point
from softprop.theory.minimal import MMParams, all_forms

#: figure-level parameters of [fig3] (kind per key; see softprop.apps.reproduce.check_figure_params)
PARAMS = {"A": "float", "C1": "table_of_float_lists"}

CAPTION = ("Propulsion step Delta x as a function of the capillary number of the forward flow section, C1, "
           "for different particles in unbounded flows (A = 2), in units of the initial diameters d0.")


def _grids(params: dict, preset: str) -> dict:
    return params.get("C1") or {
        "minimal": [0.1, 0.25, 0.5, 0.75, 1.0],
        "ring": [0.1, 0.25, 0.5, 0.75, 1.0],
        "capsule": [0.25, 0.5, 0.75, 1.0] if preset == "quick" else [0.25, 0.5, 0.75, 1.0, 1.25],
    }


def _preset(params: dict) -> str:
    return "quick" if params.get("quick", True) else "full"


def points(params: dict) -> list:
    preset = _preset(params)
    A = float(params.get("A", 2.0))
    return [model_point(model, dict(u1=u1_for_C1(model, C1, preset), A=A), preset, "fig3",
                         f"{model} C1={C1:g}")
            for model, Cs in _grids(params, preset).items() for C1 in Cs]


def assemble(params: dict, results: list) -> dict:
    preset = _preset(params)
    A = float(params.get("A", 2.0))
    res = {"figure": "fig3", "preset": preset, "A": A, "caption": CAPTION, "series": {}}
    it = iter(results)
    for model, Cs in _grids(params, preset).items():
        res["series"][model] = [r for r in (next(it) for _ in Cs) if r is not None]
    base = MMParams(A=A)
    th = []
    for C1 in np.linspace(0.02, 1.0, 50):
        u1 = velocity_for_capillary(C1, base.b, base.t_R, base.w)
        f = all_forms(MMParams(u1=u1, A=A))
        th.append({"C1": f["C1"], "quasistatic": f["dx_over_d0_quasistatic"], "expansion": f["dx_over_d0_expansion"],
                   "printed": f["dx_over_d0_printed"]})
    res["theory_minimal"] = th
    return res


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


#: a step below this (in d0) is at the level of the start-up transient: its sign is not tested by the checks
SIGN_THRESHOLD = 1e-3
_THRESHOLD_TEXT = "1e-3"


def checks(res: dict) -> list:
    out = []
    for model, sign in (("minimal", 1), ("ring", -1), ("capsule", -1)):
        pts = res["series"].get(model, [])
        if len(pts) < 2:
            out.append(check(f"{model}: sign {'+' if sign > 0 else '-'}, |dx| grows with C1", "too few points", None))
            continue
        dx = [p["dx_over_d0"] for p in pts]
        # steps below 1e-3 d0 (small C1) are at the level of the start-up transient: their sign is not tested, and
        # the row says so (a "yes" beside a listed step of the other sign would otherwise read as a contradiction)
        ok = all(sign * d > 0 for d in dx if abs(d) >= SIGN_THRESHOLD) and abs(dx[-1]) > abs(dx[0])
        small = [p for p in pts if abs(p["dx_over_d0"]) < SIGN_THRESHOLD]
        exempt = (f"; |Delta x| < {_THRESHOLD_TEXT} d0 counted as zero, sign not tested: "
                  + ", ".join(f"{p['dx_over_d0']:+.4g} at C1 = {p['C1']:.3g}" for p in small)) if small else ""
        out.append(check(f"{model}: Delta x {'> 0' if sign > 0 else '< 0'} and |Delta x| grows with C1 "
                         f"(|Delta x| < {_THRESHOLD_TEXT} d0 counted as zero)",
                         "Delta x/d0 at C1 = " + ", ".join(f"{p['C1']:.3g}: {p['dx_over_d0']:+.4g}" for p in pts)
                         + exempt, ok))
    mm = res["series"].get("minimal", [])
    if mm:
        th = res["theory_minimal"]
        C = np.array([t["C1"] for t in th])
        qs = np.interp([p["C1"] for p in mm], C, [t["quasistatic"] for t in th])
        pr = np.interp([p["C1"] for p in mm], C, [t["printed"] for t in th])
        sim = np.array([p["dx_over_d0"] for p in mm])
        out.append(check("MM: the printed closed form (eq. 7) describes the simulated step",
                         f"printed / simulated = {np.median(pr / sim):.3g} (median); quasi-static / simulated = "
                         f"{np.median(qs / sim):.3g} (docs/theory_minimal_model.md)",
                         bool(abs(np.median(pr / sim) - 1) < 0.3)))
    return out


def plot(res: dict, out_dir) -> list[Path]:
    fig, ax = series_axes(res, "C1")
    th = res["theory_minimal"]
    C = [t["C1"] for t in th]
    ax.plot(C, [t["quasistatic"] for t in th], color="tab:orange", label="MM theory, quasi-static")
    ax.plot(C, [t["expansion"] for t in th], color="tab:orange", ls=":", label="MM theory, expansion")
    ax.set_xlabel(r"$C_1$")
    ax.set_title(f"A = {res['A']:g} ({res['preset']} preset)", fontsize=9)
    legend_outside(ax)
    return save(fig, out_dir, "fig3")
