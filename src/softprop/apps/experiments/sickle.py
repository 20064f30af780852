"""The paper's sorting estimate: healthy (kS = 7 uN/m) against sickle-cell (10 uN/m) RBCs, d0 = 8 um,
u1 = 4.8 mm/s, A = 4, 2w = 21 um, 250 s; the paper finds 3.6 mm and 1.3 mm of net progress.

Two estimates from the planner (softprop.apps.sorting), q = Delta x / (u1 T1):

* primary: each cell type simulated at its own regime (C1, chi, A and T1/t_R = 87 and 124) as an RBC membrane in
  the unbounded Stokesian flow (two points, about a minute each on the quick mesh);
* secondary: q interpolated in C1 from Fig. 5's walled-channel chi = 0.38 points, at no extra cost (the slit
  engine at the paper's T1 = 87 t_R by default; the lattice's quick preset runs T1 = 10 t_R).
"""
from __future__ import annotations

import sys
from pathlib import Path

from softprop.engines import DEFAULT_WALLED
from softprop.apps.experiments import fig5
from softprop.apps.experiments.common import check, legend_outside, run_figure, save, walled_label
from softprop.apps.sorting import (DEFAULT_METHOD, PAPER_EXAMPLE, PAPER_EXAMPLE_PROGRESS_MM, Study, format_table, plan,
                              regimes, simulation_points, tables_from_records)

CAPTION = ("Net progress after 250 s of healthy (kS = 7 uN/m) and sickle-cell (10 uN/m) RBCs, d0 = 8 um, "
           "u1 = 4.8 mm/s, A = 4, 2w = 21 um (paper: 3.6 mm and 1.3 mm).")


def _walled_points(params: dict) -> list:
    pts = fig5.points({k: v for k, v in params.items() if k != "stokes"} | {"chi": ["0.38"]})
    return [type(p)(p.fn, p.kwargs, p.resolved, p.label, "sickle") for p in pts]


def _stokes_points(params: dict) -> list:
    regs, _ = regimes(Study.from_inputs(**PAPER_EXAMPLE))
    return simulation_points(regs, DEFAULT_METHOD, "quick" if params.get("quick", True) else "full",
                             params.get("stokes"), group="sickle")


def points(params: dict) -> list:
    return _stokes_points(params) + _walled_points(params)


def assemble(params: dict, results: list) -> dict:
    n = len(PAPER_EXAMPLE["cells"])  # points() puts one Stokesian point per cell type first
    stokes, walled = results[:n], results[n:]
    study = Study.from_inputs(**PAPER_EXAMPLE)
    res = {"figure": "sickle", "caption": CAPTION, "paper_progress_mm": PAPER_EXAMPLE_PROGRESS_MM}
    res["plan"] = None
    if all(r is not None for r in stokes):
        p = plan(study, results=stokes, method=DEFAULT_METHOD, preset="quick" if params.get("quick", True) else "full")
        res["plan"] = p.as_dict()
        res["table"] = format_table(p)
        res["progress_mm"] = {c["name"]: c["progress_m"] * 1e3 for c in p.cells}
        res["progress_error_mm"] = {c["name"]: c["progress_error_m"] * 1e3 for c in p.cells}
    done = [r for r in walled if r is not None]
    tables = tables_from_records(done, done[0].get("method", DEFAULT_WALLED)) if done else []
    if tables:
        p2 = plan(study, tables=tables)
        res["plan_walled_interpolated"] = p2.as_dict()
        res["walled"] = walled_label(done[0])
        res["table"] = (res.get("table", "") + f"\n\nfrom Fig. 5's walled points ({res['walled']}):\n"
                        + format_table(p2)).strip()
        res["progress_mm_walled"] = {c["name"]: c["progress_m"] * 1e3 for c in p2.cells}
        res["progress_error_mm_walled"] = {c["name"]: c["progress_error_m"] * 1e3 for c in p2.cells}
    return res


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


def checks(res: dict) -> list:
    ref = res["paper_progress_mm"]
    out = []
    for key, label in (("progress_mm", "unbounded Stokesian RBC at each cell's T1/t_R"),
                       ("progress_mm_walled", f"Fig. 5's walled points ({res.get('walled', 'none')}), interpolated")):
        got = res.get(key)
        if not got:
            out.append(check(f"healthy 3.6 mm, sickle 1.3 mm after 250 s ({label})", "no points", None))
            continue
        obs = ", ".join(f"{k} {got[k]:.3g} mm (paper {ref[k]:g})" for k in ref)
        out.append(check(f"healthy RBCs progress further than sickle-cell RBCs ({label})", obs,
                         got["healthy"] > got["sickle"]))
        out.append(check(f"healthy 3.6 mm and sickle 1.3 mm after 250 s, within 30% ({label})", obs,
                         all(abs(got[k] / ref[k] - 1) < 0.3 for k in ref)))
    return out


def plot(res: dict, out_dir) -> list[Path]:
    from softprop.apps.experiments.common import subplots

    fig, ax = subplots(figsize=(5, 3.6))
    names = list(res["paper_progress_mm"])
    x = list(range(len(names)))
    bars = [("paper_progress_mm", None, "paper")]
    if res.get("progress_mm"):
        bars.append(("progress_mm", "progress_error_mm", "unbounded Stokesian RBC, own T1/t_R"))
    if res.get("progress_mm_walled"):
        bars.append(("progress_mm_walled", "progress_error_mm_walled", f"walled: {res.get('walled', '')}"))
    width = 0.8 / len(bars)
    allv = []
    for j, (key, err, lab) in enumerate(bars):
        vals = [res[key][n] for n in names]
        allv += vals
        ax.bar([i - 0.4 + (j + 0.5) * width for i in x], vals, width,
               yerr=[res[err][n] for n in names] if err else None, label=lab)
    ax.set_xticks(x, names)
    if allv and min(allv) > 0:
        ax.set_yscale("log")
    ax.set_ylabel("net progress after 250 s (mm)")
    legend_outside(ax)
    return save(fig, out_dir, "sickle")
