"""The paper's sorting estimate: healthy (kS = 7 uN/m) against sickle-cell (10 uN/m) RBCs, d0 = 8 um,
u1 = 4.8 mm/s, A = 4, 2w = 21 um, 250 s; the paper finds 3.6 mm and 1.3 mm of net progress.

The drift comes from the planner (softprop.sorting) with q = Delta x / (u1 T1) interpolated in C1 from Fig. 5's
chi = 0.38 points (the study's chi = 8/21 = 0.381), so it costs no extra simulation.
"""
from __future__ import annotations

import sys
from pathlib import Path

from softprop.experiments import fig5
from softprop.experiments.common import check, run_figure, save
from softprop.sorting import PAPER_EXAMPLE, PAPER_EXAMPLE_PROGRESS_MM, Study, format_table, plan, tables_from_records

CAPTION = ("Net progress after 250 s of healthy (kS = 7 uN/m) and sickle-cell (10 uN/m) RBCs, d0 = 8 um, "
           "u1 = 4.8 mm/s, A = 4, 2w = 21 um (paper: 3.6 mm and 1.3 mm).")


def points(params: dict) -> list:
    pts = fig5.points({**params, "chi": ["0.38"]})
    return [type(p)(p.fn, p.kwargs, p.resolved, p.label, "sickle") for p in pts]


def assemble(params: dict, results: list) -> dict:
    tables = tables_from_records([r for r in results if r is not None])
    res = {"figure": "sickle", "caption": CAPTION, "paper_progress_mm": PAPER_EXAMPLE_PROGRESS_MM}
    if not tables:
        res["plan"] = None
        return res
    p = plan(Study.from_inputs(**PAPER_EXAMPLE), tables=tables)
    res["plan"] = p.as_dict()
    res["table"] = format_table(p)
    res["progress_mm"] = {c["name"]: c["progress_m"] * 1e3 for c in p.cells}
    res["progress_error_mm"] = {c["name"]: c["progress_error_m"] * 1e3 for c in p.cells}
    return res


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


def checks(res: dict) -> list:
    if not res.get("plan"):
        return [check("healthy RBCs progress 3.6 mm, sickle 1.3 mm in 250 s", "no RBC points", None)]
    got = res["progress_mm"]
    ref = res["paper_progress_mm"]
    obs = ", ".join(f"{k} {got[k]:.3g} mm (paper {ref[k]:g})" for k in ref)
    return [check("healthy RBCs (softer) progress further than sickle-cell RBCs", obs, got["healthy"] > got["sickle"]),
            check("healthy 3.6 mm and sickle 1.3 mm after 250 s (within 30%)", obs,
                  all(abs(got[k] / ref[k] - 1) < 0.3 for k in ref))]


def plot(res: dict, out_dir) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.6))
    if res.get("plan"):
        names = list(res["paper_progress_mm"])
        x = range(len(names))
        ax.bar([i - 0.2 for i in x], [res["progress_mm"][n] for n in names], 0.4,
               yerr=[res["progress_error_mm"][n] for n in names], label="softprop (interpolated Fig. 5 points)")
        ax.bar([i + 0.2 for i in x], [res["paper_progress_mm"][n] for n in names], 0.4, label="paper")
        ax.set_xticks(list(x), names)
        if min(min(res["progress_mm"].values()), 0.1) > 0:
            ax.set_yscale("log")
    ax.set_ylabel("net progress after 250 s (mm)")
    ax.legend(fontsize=7)
    return save(fig, out_dir, "sickle")
