"""The walled study's tables in the docs (docs/walled-tables.md), generated from the packaged table.

    python scripts/walled_tables.py            # rewrites docs/walled-tables.md from softprop/data/walled_study.json
    python scripts/walled_tables.py --check    # exit 1 if the page is not what the table gives (the test does this)

It also fills the walled blocks of the other pages (docs/slit.md, docs/lbm.md, docs/deviations.md, docs/bim.md),
so that no walled number in the docs is typed: a block ``<!-- walled-steps CASE CASE ... -->`` ...
``<!-- /walled-steps ... -->`` becomes the per-period steps of those rows (``CASE@13-24`` for other periods than
1-12), ``<!-- walled-summary CASE ... -->`` their one-protocol summary (paper, P5-12, last 8, settled, drift),
``<!-- walled-twin BASE TWIN -->`` a twin's divergence from its base, and ``<!-- walled-bim beside -->`` /
``<!-- walled-bim first-order -->`` the boundary-integral rows beside the slit rows and the immersed boundary's
first-order extrapolation against them. The markers name the rows, the script writes the numbers.

Every number on the page is computed here from the rows' per-period steps (``dx_over_d0``) and their end volume
change; nothing is typed. One protocol is applied to every row (issue 38 item 5), so that rows of different lengths
are compared on the same periods:

* ``paper``: the paper's protocol, the mean of periods 1-3 from the rest shape;
* ``P5-12``: the mean of periods 5-12 and its standard error (every row of the resolution and mesh series has 12
  periods or more; the start transient of the first four periods is left out);
* ``last 8``: the mean of the last eight periods, the standard error and the trend (later half minus earlier half);
  ``settled`` is :func:`softprop.apps.experiments.walled.settled_steps`'s verdict.

The resolution series are reported as brackets (the values at the two finest grids) and the successive differences,
not as an extrapolation: a series whose differences do not shrink is marked outside its asymptotic range.
"""
from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path

import numpy as np

from softprop.apps.experiments import walled
from softprop.models.particles.mesh import biconcave, icosphere, mean_edge_length

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "walled-tables.md"
#: the common window of the resolution and mesh series (1-based periods, inclusive)
WINDOW = (5, 12)
#: the soft-side two-engine comparison's window (the lattice's half_long has 16 periods)
SOFT_WINDOW = (4, 16)
PAPER_PERIODS = 3
#: the pages whose walled blocks this script fills
BLOCK_PAGES = tuple(ROOT / "docs" / n for n in ("slit.md", "lbm.md", "deviations.md", "bim.md"))
#: a walled block: its kind, the row names (with an optional @lo-hi period range) and the body
BLOCK = re.compile(r"<!-- (walled-steps|walled-summary|walled-twin|walled-bim) ([^>]*?) -->\n.*?<!-- /\1 \2 -->",
                   re.S)


def edge_over_r0(subdivisions: int) -> float:
    """Mean edge of the biconcave mesh of ``10 * 4**subdivisions + 2`` nodes, in units of r0 (= dx / r0 x edge/dx)."""
    x, f = icosphere(subdivisions)
    return mean_edge_length(biconcave(x, 1.0), f)


def window(dx: np.ndarray, lo: int, hi: int) -> tuple[float, float] | None:
    """Mean and standard error of periods ``lo``..``hi`` (1-based, inclusive), or None if the row is shorter."""
    if dx.size < hi:
        return None
    w = dx[lo - 1:hi]
    return float(w.mean()), float(w.std(ddof=1) / math.sqrt(w.size))


def kernel_of(p: dict) -> str:
    """The immersed-boundary kernel of a row's lattice block or a case's parameters; "-" for the boundary integral,
    which has none (its rows carry the lattice key's default)."""
    return "-" if p.get("engine") == "bim" else (p.get("kernel") or "peskin4")


def describe(case: str, row: dict, edges: dict) -> dict:
    lat, dx = row["lattice"], np.asarray(row["dx_over_d0"], float)
    sub = int(lat.get("subdivisions") or 3)
    s = walled.settled(row)
    vol = row["volume_change"]
    vol_end = float(vol[-1] if isinstance(vol, list) else vol)
    return {"case": case, "engine": lat.get("engine") or "lbm", "C1": row["groups"]["C1"],
            "chi": row["groups"]["chi"], "T1_over_tR": row["groups"]["T1_over_tR"], "T1": float(lat["T1"]), "A": float(lat["A"]), "r0": float(lat["r0"]),
            "kernel": kernel_of(lat),
            "nodes": walled.mesh_nodes(lat),
            "edge_dx": edges[sub] * float(lat["r0"]), "periods": int(dx.size),
            "paper": float(dx[:PAPER_PERIODS].mean()) if dx.size >= PAPER_PERIODS else None,
            "window": window(dx, *WINDOW), "last": s, "volume_per_period": vol_end / dx.size, "dx": dx,
            "drift": row.get("shape_drift"), "v_half": np.asarray(row.get("v_half_over_u") or [], float),
            # the step the run took (t_R): its period over its steps per period (the config's 0 is the default)
            "dt_given": float(lat.get("dt_over_tR") or 0.0), "integrator": lat.get("integrator"),
            # the bim engine's smooth-part grid (bim_grid; 1 for every other engine and the rows before the key)
            "grid": int(lat.get("bim_grid") or 1), "alpha": _split_of(lat),
            "dt_taken": dx.size * (1.0 + float(lat["A"])) * row["groups"]["T1_over_tR"] / row["steps"]
            if row.get("steps") and lat.get("waveform", "rectangular") == "rectangular" else None}


def _split_of(lat: dict) -> float | None:
    """A bim row's split parameter (its bim_alpha; 0 is the engine's default, the same rule); None off bim."""
    if lat.get("engine") != "bim":
        return None
    from softprop.hydro.bim_slit import default_alpha

    return float(lat.get("bim_alpha") or default_alpha(0.5 * float(lat["ny"]), float(lat["r0"])))


def is_variant(d: dict) -> bool:
    """A numerical variant of a row (a given time step, or a refined bim grid): compared with its base row in
    :func:`bim_dt`, left out of the tables that compare points."""
    return bool(d["dt_given"]) or d["grid"] != 1


def _drift(d: dict, what: str) -> str:
    """A row's drift of volume (or area) per period: from its section ends where the row has them (runs since
    2026-12-24, and every slit row, recomputed from its committed run state by ``benchmarks.walled_controls
    --refresh-shape``), else the volume's end change over its periods (marked ``end``): the lattice rows, whose run
    states are not kept, have no area."""
    dr = d["drift"]
    if dr is not None and dr.get(f"{what}_drift_per_period") is not None:
        return f"{dr[f'{what}_drift_per_period']:+.1e}"
    return f"{d['volume_per_period']:+.1e} (end)" if what == "volume" else ""


def _f(v, fmt="+.4f") -> str:
    return "" if v is None else format(v, fmt)


def _pm(w) -> str:
    """``mean ± error``: four decimals, six where the mean is below 1e-3 d0 (the stiff end at r0 = 9)."""
    if w is None:
        return ""
    return f"{w[0]:+.6f} ± {w[1]:.6f}" if abs(w[0]) < 1e-3 else f"{w[0]:+.4f} ± {w[1]:.4f}"


def every_row(rows: list[dict]) -> list[str]:
    out = ["| case | engine | C1 | chi | A | r0 | kernel | nodes | edge/dx | periods | paper (P1-3) | P5-12 | "
           "last 8 ± sem | trend | settled | volume drift per period | area drift per period |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for d in rows:
        s = d["last"]
        out.append(f"| `{d['case']}` | {d['engine']} | {d['C1']:.3f} | {d['chi']:.3f} | {d['A']:g} | {d['r0']:g} | "
                   f"{d['kernel']} | {d['nodes']} | {d['edge_dx']:.2f} | {d['periods']} | {_f(d['paper'])} | "
                   f"{_pm(d['window'])} | {s['mean']:+.4f} ± {s['sem']:.4f} | {s['trend']:+.4f} | "
                   f"{'yes' if s['settled'] else 'no'} | {_drift(d, 'volume')} | {_drift(d, 'area')} |")
    return out


def _series_rows(rows: list[dict], c1: float) -> list[dict]:
    """The slit resolution series at ``c1`` (642 nodes, peskin4, A = 4, chi ~0.38, the preset's T1): at each r0 the
    longest run."""
    best: dict[float, dict] = {}
    for d in rows:
        if (d["engine"] == "slit" and abs(d["C1"] - c1) < 1e-6 and d["nodes"] == 642 and d["kernel"] == "peskin4"
                and d["A"] == 4 and d["chi"] < 0.4 and abs(d["T1_over_tR"] - 87.0) < 1.0
                and d["case"].startswith(("slit_r", "slit_f5_C")) and "rkc2" not in d["case"]):
            if d["r0"] not in best or d["periods"] > best[d["r0"]]["periods"]:
                best[d["r0"]] = d
    return [best[r] for r in sorted(best)]


def resolution(rows: list[dict]) -> list[str]:
    out = []
    for c1 in (0.015, 0.03, 0.06):
        series = _series_rows(rows, c1)
        if not series:
            continue
        out += [f"**C1 = {c1:g}** (slit, 642 nodes: the mesh edge grows with r0)", "",
                "| r0 | chi | edge/dx | longest run | periods | paper (P1-3) | P5-12 | difference to the coarser grid "
                "(P5-12) | last 8 ± sem | settled |",
                "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        prev, diffs = None, []
        for d in series:
            w = d["window"]
            diff = None if prev is None or w is None or prev["window"] is None else w[0] - prev["window"][0]
            if diff is not None:
                diffs.append(diff)
            s = d["last"]
            out.append(f"| {d['r0']:g} | {d['chi']:.3f} | {d['edge_dx']:.2f} | `{d['case']}` | {d['periods']} | "
                       f"{_f(d['paper'])} | "
                       f"{_pm(w)} | {_f(diff)} | {s['mean']:+.4f} ± {s['sem']:.4f} | "
                       f"{'yes' if s['settled'] else 'no'} |")
            prev = d
        fine = [d["window"][0] for d in series[-2:] if d["window"] is not None]
        shrinking = len(diffs) >= 2 and all(abs(b) < abs(a) for a, b in zip(diffs, diffs[1:]))
        monotone = len(diffs) >= 1 and (all(x > 0 for x in diffs) or all(x < 0 for x in diffs))
        out += ["", f"Bracket of the two finest grids (P5-12): {min(fine):+.4f} .. {max(fine):+.4f} d0. "
                f"Successive differences {', '.join(f'{x:+.4f}' for x in diffs)}: "
                + ("shrinking and of one sign, in the asymptotic range." if shrinking and monotone else
                   "**not** shrinking monotonically: the series is outside its asymptotic range, and no order or "
                   "continuum value is read from it."), ""]
    return out


def mesh(rows: list[dict]) -> list[str]:
    out = ["| grid r0 | C1 | 642-node run | 2562-node run | common periods | 642 mean | 2562 mean | "
           "2562 / 642 |", "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    by = {d["case"]: d for d in rows}
    for coarse, fine in (("slit_r45_C03", "slit_r45_C03_m2562"), ("slit_r9_C03_24", "slit_r9_C03_m2562")):
        if coarse not in by or fine not in by:
            continue
        a, b = by[coarse], by[fine]
        n = min(a["periods"], b["periods"])
        lo = min(WINDOW[0], n)
        ma, mb = a["dx"][lo - 1:n].mean(), b["dx"][lo - 1:n].mean()
        out.append(f"| {a['r0']:g} | {a['C1']:g} | `{coarse}` (edge {a['edge_dx']:.2f} dx) | `{fine}` "
                   f"(edge {b['edge_dx']:.2f} dx) | {lo}-{n} | {ma:+.4f} | {mb:+.4f} | {mb / ma:.2f} |")
    return out


#: the soft-side pairs (label, slit row, lattice row, last period of the window or None for the shorter row's
#: length): the earlier pairs on the lattice's 16 periods, the equal-length ones (issue 38 item 6) on all
SOFT_PAIRS = (("C1 = 0.12", "slit_r45_C12_long", "half_long", SOFT_WINDOW[1]),
              ("C1 = 0.12, A = 1", "slit_r45_C12_A1_long", "half_A1_long", SOFT_WINDOW[1]),
              ("C1 = 0.09", "slit_f5_C09", "half_C09", SOFT_WINDOW[1]),
              ("sickle cell", "slit_sickle", "half_sickle", SOFT_WINDOW[1]),
              ("C1 = 0.12, equal length, same start", "slit_r45_C12_long", "half_C12_periodic_46", None),
              ("C1 = 0.12, same start, lattice at Re / 2", "slit_r45_C12_long", "half_C12_Re_half_periodic_40",
               None),
              ("sickle cell, equal length, same start", "slit_sickle_40", "half_sickle_periodic_40", None))


def soft_side(rows: list[dict]) -> list[str]:
    out = ["| point | slit run | lattice run | periods | slit mean ± sem | lattice mean ± sem | slit - lattice | "
           "difference / its error | long-run slit; lattice (± correlated error) | their difference / its error |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    by = {d["case"]: d for d in rows}
    for label, sc, lc, hi in SOFT_PAIRS:
        if sc not in by or lc not in by:
            continue
        n = min(by[sc]["periods"], by[lc]["periods"], hi or 10**9)
        lo = min(SOFT_WINDOW[0], n)
        ws = window(by[sc]["dx"], lo, n)
        wl = window(by[lc]["dx"], lo, n)
        diff = ws[0] - wl[0]
        err = math.hypot(ws[1], wl[1])
        # the long-run mean over whole cycles of the slow mode, its error from the correlated series
        # (walled.long_run); only where both rows are long enough for it and the pair is of equal length
        ls, ll = (walled.long_run({"dx_over_d0": by[c]["dx"]}) if hi is None else None for c in (sc, lc))
        long_text = ratio = ""
        if ls and ll:
            long_text = f"{_pm((ls['mean'], ls['error']))}; {_pm((ll['mean'], ll['error']))}"
            ratio = f"{abs(ls['mean'] - ll['mean']) / math.hypot(ls['error'], ll['error']):.1f}"
        out.append(f"| {label} | `{sc}` | `{lc}` | {lo}-{n} | {_pm(ws)} | {_pm(wl)} | {diff:+.4f} | "
                   f"{abs(diff) / err:.1f} | {long_text} | {ratio} |")
    return out


def _slit_at(b: dict, rows: list[dict]) -> list[dict]:
    """The slit rows (peskin4) at bim row ``b``'s point: its C1, A, T1/t_R and confinement. The same chi to 1e-3:
    preset half's r0 = 9 rows have ny = 47 (chi 0.383), and v/u~ moves by ~0.5 per unit chi there (r0 = 4.5:
    chi 0.375 -> 0.5), more than the grid's first order between r0 = 4.5 and 9."""
    return [d for d in rows if d["engine"] == "slit" and abs(d["C1"] - b["C1"]) < 1e-6 and d["A"] == b["A"]
            and abs(d["chi"] - b["chi"]) < 1e-3 and abs(d["T1_over_tR"] - b["T1_over_tR"]) < 1.0
            and d["kernel"] == "peskin4"]


#: the numerical floor of the boundary integral's step (benchmarks/floor.py's JSON: docs/bim.md "The numerical floor
#: of the engine")
FLOOR_JSON = ROOT / "benchmarks" / "data" / "floor.json"


def bim_mesh_floor(path: Path = FLOOR_JSON) -> dict[int, dict]:
    """The relative mesh floor of a bim row's step, per mesh, from the floor study at C1 = 0.03 (period 2, the
    settled step): ``roll``, the spread of the step under a 90-degree roll of the mesh at that mesh; ``refine``,
    the step's change to the next mesh (162 -> 642 nodes) relative to the coarser mesh's step, where both were
    run; at the finest mesh, where no finer one was run, ``refine`` is the first-order estimate of its own error
    from the change from the coarser mesh (|s_fine - s_coarse| / (2 - 1) / |s_fine|: the roll spread falls about
    as the edge length, 20% -> 11%, so the order is assumed 1, not observed) and ``assumed`` says so. ``floor`` is
    the larger of ``roll`` and ``refine``. The study is at one point; the rows of other C1 carry its relative size
    (a scaling assumed, not measured)."""
    import json

    data = json.loads(path.read_text())
    cases, floor = data["cases"], data["floor"]
    out: dict[int, dict] = {}
    groups = ((162, "inv_bim_base", "invariance_bim_spread_relative"),
              (642, "inv_bim_base_m642", "invariance_bim_m642_spread_relative"))
    prev = [None] + list(groups[:-1])
    for (nodes, base, key), nxt, low in zip(groups, list(groups[1:]) + [None], prev):
        if key not in floor or base not in cases:
            continue
        roll = float(floor[key][-1])
        refine, assumed = None, False
        here = cases[base]["dx_over_d0"][-1]
        if nxt is not None and nxt[1] in cases:
            refine = abs(cases[nxt[1]]["dx_over_d0"][-1] - here) / abs(here)
        elif low is not None and low[1] in cases:
            refine, assumed = abs(here - cases[low[1]]["dx_over_d0"][-1]) / abs(here), True
        out[nodes] = {"roll": roll, "refine": refine, "floor": max(roll, refine or 0.0), "assumed": assumed}
    # the roll measured at another C1 (162 nodes): that row's floor uses its own roll beside the C1 = 0.03 change
    # to the next mesh
    key = "invariance_bim_C015_spread_relative"
    if 162 in out and key in floor and "inv_bim_base_C015" in cases:
        c1 = round(float(cases["inv_bim_base_C015"]["C1"]), 6)
        out[162]["roll_at"] = {c1: float(floor[key][-1])}
    return out


def row_floor(fl: dict, C1: float) -> float:
    """The relative mesh floor of a bim row at ``C1`` from its mesh's entry of :func:`bim_mesh_floor`: the roll
    measured at that C1 where there is one, else the C1 = 0.03 roll, and the larger of it and the change to the
    next mesh."""
    roll = fl.get("roll_at", {}).get(round(float(C1), 6), fl["roll"])
    return max(roll, fl["refine"] or 0.0)


def bim_beside_slit(rows: list[dict]) -> list[str]:
    """Each boundary-integral row beside the slit rows of the same point (C1, chi, A, T1/t_R, r0): the forward
    v/u~ of period 1 (the same start, before any slow mode: the hydrodynamics alone) and the step over the common
    window, the bim row the reference (issue 41: "the differences reported per row, with the bim row the
    reference"). The bim step's error is its mesh floor (:func:`bim_mesh_floor`), not the periods' scatter (a
    settled deterministic run's sem is its round-off); the ratio carries it: (slit/bim) x the floor."""
    mesh_floor = bim_mesh_floor()
    out = ["| bim row | nodes | periods | slit row | nodes | forward v/u~, period 1 (bim; slit - bim) | common "
           "periods | bim mean ± sem | bim mesh floor (relative) | slit mean ± sem | (slit - bim) / bim ± the bim "
           "floor |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    # the time-step and grid variants are bim_dt's (their base row is the reference here)
    bims = [d for d in rows if d["engine"] == "bim" and not is_variant(d)]
    for b in bims:
        same = [d for d in _slit_at(b, rows) if d["r0"] == b["r0"]]
        # per mesh the longest slit run
        best: dict[int, dict] = {}
        for d in same:
            if d["nodes"] not in best or d["periods"] > best[d["nodes"]]["periods"]:
                best[d["nodes"]] = d
        for nodes in sorted(best):
            sl = best[nodes]
            n = min(b["periods"], sl["periods"], WINDOW[1])
            lo = min(WINDOW[0], n)
            wb, ws = window(b["dx"], lo, n), window(sl["dx"], lo, n)
            vb = b["v_half"][0] if b["v_half"].size else math.nan
            vs = sl["v_half"][0] if sl["v_half"].size else math.nan
            rel = (ws[0] - wb[0]) / abs(wb[0]) if wb and ws and wb[0] else None
            fl = mesh_floor.get(b["nodes"])
            f_row = None if fl is None else row_floor(fl, b["C1"])
            ftext = "" if fl is None else f"{f_row:.2f}{' (order 1 assumed)' if fl['assumed'] else ''}"
            rtext = _f(rel, "+.2f")
            if fl is not None and rel is not None:
                rtext += f" ± {abs(ws[0] / wb[0]) * f_row:.2f}"
            out.append(f"| `{b['case']}` | {b['nodes']} | {b['periods']} | `{sl['case']}` | {sl['nodes']} | "
                       f"{vb:.6f}; {vs - vb:+.2e} | {lo}-{n} | {_pm(wb)} | {ftext} | {_pm(ws)} | {rtext} |")
    if not bims:
        out.append("| (no finished bim row yet: see \"Runs in progress\") | | | | | | | | | | |")
    return out


def same_protocol(rows: list[dict]) -> list[str]:
    """Each boundary-integral row beside the slit row of the same point, r0, mesh, time scheme and step (the same
    start and periods): the two differ in the hydrodynamics alone. ``spread`` is the largest minus the smallest
    step over periods 5-12: a settled row's is its round-off, a slow shape mode's its amplitude."""
    out = ["| C1 | nodes | scheme | engine | row | P1 | P2 | P5-12 mean ± sem | spread P5-12 | trend (last 8) | "
           "settled | forward v/u~, P1 |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    n = 0
    for b in sorted((d for d in rows if d["engine"] == "bim" and not is_variant(d)),
                    key=lambda d: (d["C1"], d["nodes"])):
        same = [d for d in _slit_at(b, rows) if d["r0"] == b["r0"] and d["nodes"] == b["nodes"]
                and d["integrator"] == b["integrator"] and d["dt_given"] == b["dt_given"]
                and d["periods"] >= b["periods"]]
        if not same or b["periods"] < WINDOW[1]:
            continue
        n += 1
        for d in (b, min(same, key=lambda d: d["periods"])):
            w = d["dx"][WINDOW[0] - 1:WINDOW[1]]
            s = d["last"]
            v = d["v_half"][0] if d["v_half"].size else math.nan
            out.append(f"| {b['C1']:.3f} | {b['nodes']} | {b['integrator']} | {d['engine']} | `{d['case']}` | "
                       f"{d['dx'][0]:+.4f} | {d['dx'][1]:+.4f} | {_pm(window(d['dx'], *WINDOW))} | "
                       f"{float(w.max() - w.min()):.1e} | {s['trend']:+.4f} | {'yes' if s['settled'] else 'no'} | "
                       f"{v:.5f} |")
    if not n:
        out.append("| (no bim row with a slit row of the same protocol yet) | | | | | | | | | | | |")
    return out


def bim_dt(rows: list[dict]) -> list[str]:
    """The boundary integral's numerical floor in time and grid: each bim row run at a given step (``_dt``) or on a
    refined smooth-part grid (``_grid``, bim_grid) beside its base row (the same case at the default step, rkc2
    0.25 t_R, and grid), per period; the base row the reference."""
    out = ["| bim row | nodes | dt / t_R (taken) | grid: bim_grid (alpha dx) | forward v/u~, period 1 | "
           "step, period 1 | step, period 2 | period 2: row - base | (row - base) / base |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    by = {d["case"]: d for d in rows}

    def base_of(case: str) -> str:
        for tag in ("_dt", "_grid"):
            case = case.rsplit(tag, 1)[0]
        return case

    bases = sorted({base_of(c) for c, d in by.items() if d["engine"] == "bim" and is_variant(d)})
    for base in bases:
        if base not in by:
            continue
        group = [by[base]] + sorted((d for c, d in by.items() if c != base and base_of(c) == base),
                                    key=lambda d: (d["grid"], d["dt_given"]))
        b2 = by[base]["dx"][1] if by[base]["dx"].size > 1 else math.nan
        for d in sorted(group, key=lambda d: (d["grid"], d["dt_taken"] or 0.0)):
            p2 = d["dx"][1] if d["dx"].size > 1 else math.nan
            v1 = d["v_half"][0] if d["v_half"].size else math.nan
            ref = d is by[base]
            adx = f" ({d['alpha'] / d['grid']:.3f})" if d["alpha"] else ""
            out.append(f"| `{d['case']}` | {d['nodes']} | {d['dt_taken']:.4g} | {d['grid']}{adx} | {v1:.6f} | "
                       f"{d['dx'][0]:+.6f} | {p2:+.6f} | {'(base)' if ref else f'{p2 - b2:+.2e}'} | "
                       f"{'' if ref else f'{(p2 - b2) / abs(b2):+.1e}'} |")
    if len(out) == 2:
        out.append("| (no time-step or grid variant of a bim row yet) | | | | | | | | |")
    return out


def orbit_table(table: dict, by: dict) -> list[str]:
    """The orbit searches of the table (``orbits``: ``softprop orbit`` from a long run's state): the orbit's step
    and residual beside the plain run it started from (its last-8 mean), the search's cost and the leading Floquet
    multipliers (Ritz values with their residual bounds where the search computed them from one Krylov space)."""
    orbits = table.get("orbits") or {}
    out = ["| search | engine | r0 | nodes | C1 | started from (periods) | converged | step / d0 | residual / d0 | "
           "period maps | plain run, last 8 ± sem | max abs multiplier | leading multipliers, abs (phase) | stable |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, o in orbits.items():
        lat = o["lattice"]
        base = Path(o["start_from"]).name if o.get("start_from") else None
        plain = by.get(base)
        # Ritz values (multiplier_products > 0) carry their residual bounds; ARPACK's are converged to 1e-6
        # each value's error: its Ritz residual bound or the Jacobian products' accuracy, the larger
        mults = ", ".join(f"{m['abs']:.4f} ± {multiplier_error(o, k):.1e} ({m['phase']:+.2f})"
                          for k, m in list(enumerate(o.get("multipliers") or []))[:4])
        mx = o.get("max_abs_multiplier")
        out.append(f"| `{name}` | {o['engine']} | {lat['r0']:g} | {walled.mesh_nodes(lat)} | "
                   f"{o['C1']:.3f} | `{base or 'start shape'}` ({o.get('start_run_periods') or 0}) | "
                   f"{'yes' if o['converged'] else 'no'} | {o['dx_over_d0']:+.5f} | {o['residual_over_d0']:.1e} | "
                   f"{o['period_maps']} | "
                   + (f"{plain['last']['mean']:+.4f} ± {plain['last']['sem']:.4f}" if plain else "") + " | "
                   f"{'' if mx is None else format(mx, '.4f')} | {mults} | "
                   f"{'' if o.get('stable') is None else ('yes' if o['stable'] else 'no')} |")
    if not orbits:
        out.append("| (no orbit search in the table yet) | | | | | | | | | | | | | |")
    return out


#: the fixed-edge pairs of the slit series (grid r0, mesh nodes): the same mesh edge in dx (~0.58) at two grids
FIXED_EDGE = ((4.5, 642), (9.0, 2562))


def ib_against_bim(rows: list[dict]) -> list[str]:
    """The immersed boundary's forward v/u~ (period 1, from the same start) along the fixed-edge slit series,
    its first-order extrapolation in 1/r0 (the immersed boundary's order, Mori 2008; two grids, so the order is
    assumed, not observed) and the boundary-integral value of the same point; and the same for the step."""
    out = ["| C1 | chi | slit, r0 = 4.5 (642) | slit, r0 = 9 (2562) | first order in 1/r0 (2 x r0 9 - r0 4.5) | bim "
           "row (nodes) | bim | extrapolated - bim | order that would meet bim | step P5-12: slit 4.5; 9; "
           "extrapolated | bim step P5-12 |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    # the time-step and grid variants are bim_dt's (their base row stands for them here)
    bims = [d for d in rows if d["engine"] == "bim" and d["A"] == 4 and d["v_half"].size and not is_variant(d)]
    for b in sorted(bims, key=lambda d: (d["C1"], d["nodes"])):
        pair = []
        for r0, nodes in FIXED_EDGE:
            cands = [d for d in _slit_at(b, rows) if d["r0"] == r0 and d["nodes"] == nodes and d["v_half"].size]
            if cands:
                pair.append(max(cands, key=lambda d: d["periods"]))
        if len(pair) < 2:
            continue
        (a, c), vb = pair, b["v_half"][0]
        va, vc = a["v_half"][0], c["v_half"][0]
        # v(r0) = v_inf - k / r0 through the two grids (r0 = 4.5, 9): v_inf = 2 v(9) - v(4.5)
        v_inf = 2.0 * vc - va
        # the order p whose two-grid extrapolation v(9) + (v(9) - v(4.5)) / (2^p - 1) is the bim value
        order = (math.log2(1.0 + (vc - va) / (vb - vc)) if (vb - vc) * (vc - va) > 0 else None)
        wa, wc, wb = window(a["dx"], *WINDOW), window(c["dx"], *WINDOW), window(b["dx"], *WINDOW)
        steps = (f"{wa[0]:+.4f}; {wc[0]:+.4f}; {2 * wc[0] - wa[0]:+.4f}" if wa and wc else "")
        out.append(f"| {b['C1']:g} | {b['chi']:.3f} | {va:.5f} (`{a['case']}`) | {vc:.5f} (`{c['case']}`) | "
                   f"{v_inf:.5f} | `{b['case']}` ({b['nodes']}) | {vb:.5f} | {v_inf - vb:+.5f} | "
                   f"{_f(order, '.2f')} | {steps} | "
                   f"{'' if wb is None else format(wb[0], '+.4f')} |")
    if len(out) == 2:
        out.append("| (no bim row with both fixed-edge slit rows at its confinement yet) | | | | | | | | | | |")
    return out


def start_transient(rows: list[dict]) -> list[str]:
    """The paper's protocol at the stiff end: where the 3-period mean from rest is negative while the long run
    settles positive."""
    out = ["| case | r0 | chi | C1 | paper (P1-3) | last 8 ± sem | settled |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    for d in rows:
        if d["engine"] == "slit" and d["C1"] <= 0.0301 and d["A"] == 4 and d["paper"] is not None \
                and d["paper"] < 0:
            s = d["last"]
            out.append(f"| `{d['case']}` | {d['r0']:g} | {d['chi']:.3f} | {d['C1']:g} | {d['paper']:+.4f} | "
                       f"{s['mean']:+.4f} ± {s['sem']:.4f} | {'yes' if s['settled'] else 'no'} |")
    return out


def _tracked(folder: Path) -> set[Path] | None:
    """The files under ``folder`` that git tracks (staged ones included), or None outside a git work tree."""
    import subprocess

    try:
        r = subprocess.run(["git", "ls-files", "-z", "--", str(folder)], cwd=ROOT, capture_output=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return None
    if r.returncode != 0:
        return None
    return {(ROOT / f).resolve() for f in r.stdout.decode().split("\0") if f}


def in_progress(runs_dir: Path | None = None) -> list[str]:
    """The unfinished runs of the study (committed checkpoints in studies/walled_runs/ short of their case's
    periods): the steps of their periods so far, from each checkpoint's stroboscopic centre positions."""
    sys.path.insert(0, str(ROOT))
    from benchmarks.walled_controls import CASES, params_of

    runs_dir = ROOT / "studies" / "walled_runs" if runs_dir is None else runs_dir
    tracked = _tracked(runs_dir)
    out = ["| case | periods done / planned | r0 | nodes | kernel | steps so far (d0 per period) |",
           "| --- | --- | --- | --- | --- | --- |"]
    for d in sorted(runs_dir.iterdir()) if runs_dir.is_dir() else []:
        ck = d / "checkpoint.npz"
        # a run started here but not committed is not on the page: a clean clone (CI) has no such checkpoint
        if d.name not in CASES or not ck.exists() or (tracked is not None and ck.resolve() not in tracked):
            continue
        with np.load(ck) as a:
            done, strobe = int(a["period"]), np.asarray(a["strobe_x"], float)
        p = params_of(d.name)
        if done >= int(p.get("periods", 0)):
            continue
        r0 = float(p.get("r0", 4.5))
        steps = np.diff(strobe) / (2 * r0)
        out.append(f"| `{d.name}` | {done} / {p['periods']} | {r0:g} | {walled.mesh_nodes(p)} "
                   f"| {kernel_of(p)} | {', '.join(f'{v:+.4f}' for v in steps)} |")
    return out


def _spec(token: str) -> tuple[str, int, int | None]:
    case, _, rng = token.partition("@")
    if not rng:
        return case, 1, None
    lo, _, hi = rng.partition("-")
    return case, int(lo), int(hi)


def steps_block(by: dict, tokens: list[str]) -> list[str]:
    """Per-period steps (d0) of the named rows: one table row per name, its periods (1-12 unless ``@lo-hi``) in
    order; six decimals for a row whose steps are all below 1e-3 d0."""
    specs = [_spec(t) for t in tokens]
    missing = [c for c, _, _ in specs if c not in by]
    if missing:
        raise SystemExit(f"walled-steps block names rows not in the table: {', '.join(missing)}")
    ranges = [(lo, min(hi, by[c]["periods"]) if hi else min(by[c]["periods"], lo + 11)) for c, lo, hi in specs]
    n = max(hi - lo + 1 for lo, hi in ranges)
    out = ["| row | periods | engine | r0 | nodes | " + " | ".join(f"{k}." for k in range(1, n + 1)) + " |",
           "| --- | --- | --- | --- | --- | " + " | ".join("---" for _ in range(n)) + " |"]
    for (c, _, _), (lo, hi) in zip(specs, ranges):
        d = by[c]
        v = d["dx"][lo - 1:hi]
        fmt = "+.6f" if np.abs(v).max() < 1e-3 else "+.4f"
        cells = [format(x, fmt) for x in v] + [""] * (n - v.size)
        out.append(f"| `{c}` | {lo}-{hi} | {d['engine']} | {d['r0']:g} | {d['nodes']} | " + " | ".join(cells) + " |")
    return out


def summary_block(by: dict, tokens: list[str]) -> list[str]:
    """The one-protocol summary of the named rows (as the page's every-row table, fewer columns)."""
    missing = [t for t in tokens if t not in by]
    if missing:
        raise SystemExit(f"walled-summary block names rows not in the table: {', '.join(missing)}")
    out = ["| row | engine | C1 | chi | A | r0 | nodes | periods | paper (P1-3) | P5-12 | last 8 ± sem | trend | "
           "settled | volume drift per period |",
           "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for c in tokens:
        d, s = by[c], by[c]["last"]
        out.append(f"| `{c}` | {d['engine']} | {d['C1']:.3f} | {d['chi']:.3f} | {d['A']:g} | {d['r0']:g} | "
                   f"{d['nodes']} | {d['periods']} | {_f(d['paper'])} | {_pm(d['window'])} | "
                   f"{_pm((s['mean'], s['sem']))} | {s['trend']:+.1e} | {'yes' if s['settled'] else 'no'} | "
                   f"{_drift(d, 'volume')} |")
    return out


def twin_block(by: dict, tokens: list[str]) -> list[str]:
    """A run beside its twin (the same run from a perturbed start): per period both steps and their difference,
    the e-folding rate of the difference (a least-squares line through log |difference| over the periods before it
    reaches a tenth of the step) and the first period where it does (the twins have decorrelated)."""
    if len(tokens) != 2 or any(t not in by for t in tokens):
        raise SystemExit(f"walled-twin block needs two rows of the table, got {' '.join(tokens)}")
    a, b = by[tokens[0]], by[tokens[1]]
    n = min(a["periods"], b["periods"])
    diff = b["dx"][:n] - a["dx"][:n]
    scale = max(float(np.abs(a["dx"][:n]).mean()), 1e-12)
    out = ["| period | " + f"`{tokens[0]}` | `{tokens[1]}` | difference | difference / mean step |",
           "| --- | --- | --- | --- | --- |"]
    for k in range(n):
        out.append(f"| {k + 1} | {a['dx'][k]:+.6f} | {b['dx'][k]:+.6f} | {diff[k]:+.2e} | {diff[k] / scale:+.2e} |")
    big = np.flatnonzero(np.abs(diff) > 0.1 * scale)
    first = int(big[0]) + 1 if big.size else None
    upto = (first - 1) if first else n
    ks = np.arange(1, upto + 1)
    ok = np.abs(diff[:upto]) > 0
    line = ""
    if ok.sum() >= 3:
        rate = float(np.polyfit(ks[ok], np.log(np.abs(diff[:upto][ok])), 1)[0])
        line = (f"The difference grows by a factor {math.exp(rate):.3g} per period (e-folding fit over periods "
                f"{int(ks[ok][0])}-{int(ks[ok][-1])}); ")
    line += (f"it exceeds a tenth of the mean step from period {first}: the twins have decorrelated."
             if first else f"it stays below a tenth of the mean step over all {n} periods.")
    growth = shape_growth(tokens[0], tokens[1], a, ROOT / "studies" / "walled_runs")
    return out + ["", line + ("" if growth is None else " " + growth)]


def shape_fit(base: str, twin: str, row: dict, runs_dir: Path) -> dict | None:
    """The twins' shape difference (node positions about their centroids, largest over the nodes, in d0) from the
    snapshots of their committed run states: its plateau, the periods it covers, and where it grows, the period it
    leaves the plateau (10x), the e-folding rate per t_R of a line through log difference from there to 1e-2 d0
    and the difference it reaches. None without both states (or a growth of under three snapshots)."""
    pa, pb = runs_dir / base / "checkpoint.npz", runs_dir / twin / "checkpoint.npz"
    if not (pa.exists() and pb.exists()):
        return None
    with np.load(pa) as a, np.load(pb) as b:
        n = min(a["snap_t"].size, b["snap_t"].size)
        t = np.asarray(a["snap_t"][:n], float)
        xa, xb = np.asarray(a["snap_x"][:n], float), np.asarray(b["snap_x"][:n], float)
    d0 = 2.0 * row["r0"]
    rel = lambda x: x - x.mean(axis=2, keepdims=True)  # noqa: E731
    diff = np.abs(rel(xa) - rel(xb)).max(axis=(1, 2)) / d0
    t_R = float(row["T1"]) / float(row["T1_over_tR"])
    period = float(row["T1"]) * (1.0 + row["A"])
    plateau = float(np.median(diff[1:max(3, n // 8)]))
    up = np.flatnonzero((diff > 10 * plateau) & (np.arange(n) > 0))
    fit = {"plateau": plateau, "max": float(diff[1:].max()), "periods": t[-1] / period, "period_tR": period / t_R}
    if plateau <= 0 or up.size == 0:
        return {**fit, "grows": False}
    i0 = int(up[0])
    top = np.flatnonzero(diff[i0:] > 1e-2)
    i1 = i0 + (int(top[0]) if top.size else n - 1 - i0)
    if i1 - i0 < 2:
        return None
    rate = float(np.polyfit(t[i0:i1 + 1] / t_R, np.log(diff[i0:i1 + 1]), 1)[0])
    return {**fit, "grows": True, "onset": t[i0] / period, "rate_tR": rate, "reached": float(diff[i1]),
            "at": t[i1] / period}


def shape_growth(base: str, twin: str, row: dict, runs_dir: Path) -> str | None:
    """:func:`shape_fit` in words (the line under a twin table)."""
    f = shape_fit(base, twin, row, runs_dir)
    if f is None:
        return None
    if not f["grows"]:
        return (f"The shape difference stays at {f['max']:.1e} d0 over {f['periods']:.1f} periods (the "
                "perturbation neither grows nor decays beyond round-off): no sensitive dependence in this window.")
    return (f"The shape difference (about the centroids) stays at ~{f['plateau']:.0e} d0 until t = "
            f"{f['onset']:.1f} periods, then grows with an e-folding time of {1 / f['rate_tR']:.0f} t_R "
            f"({f['period_tR'] * f['rate_tR']:.1f} e-foldings per period) to {f['reached']:.1e} d0 at "
            f"{f['at']:.1f} periods.")


#: the twin pairs of the study (base row, twin: the same run started 1e-6 dx off along x)
TWINS = (("slit_r3_C03", "slit_r3_C03_twin"), ("slit_r45_C03", "slit_r45_C03_twin"),
         ("slit_r3_C12_45", "slit_r3_C12_twin"), ("slit_r45_C12_long", "slit_r45_C12_twin_46"))


def classes(by: dict, table: dict, runs_dir: Path | None = None) -> list[str]:
    """What the long-time state of each twinned point is (issue 40: "is there an orbit ... a classification of the
    soft side"), from three measurements: whether the plain run settles (decision 40), whether a perturbation far
    below every floor grows (the twins' shape difference: a growth rate is a finite-time estimate of the largest
    Lyapunov exponent), and the orbit searches at the point. A settled run whose perturbation neither grows nor
    decays is a stable periodic state (its multipliers inside the unit circle, the x-translation aside); a
    perturbation that grows exponentially by decades rules out a stable periodic state near the trajectory."""
    runs_dir = ROOT / "studies" / "walled_runs" if runs_dir is None else runs_dir
    orbits = table.get("orbits") or {}
    out = ["| point | plain run (periods) | settled (last 8) | twin | perturbation growth | orbit search | class |",
           "| --- | --- | --- | --- | --- | --- | --- |"]
    twins = {t for _, t in TWINS}
    for base, twin in TWINS:
        if base not in by or twin not in by:
            continue
        d = by[base]
        longest = max((r for r in by.values() if r["engine"] == d["engine"] and r["r0"] == d["r0"]
                       and r["nodes"] == d["nodes"] and abs(r["C1"] - d["C1"]) < 1e-9 and r["A"] == d["A"]
                       and r["kernel"] == d["kernel"] and abs(r["chi"] - d["chi"]) < 1e-9
                       and abs(r["T1_over_tR"] - d["T1_over_tR"]) < 1e-6 * d["T1_over_tR"]
                       and r["case"] not in twins and not is_variant(r)),
                      key=lambda r: r["periods"])
        f = shape_fit(base, twin, d, runs_dir)
        if f is None:
            growth = "(no run states)"
        elif f["grows"]:
            growth = (f"from period {f['onset']:.1f}: {f['period_tR'] * f['rate_tR']:.2f} e-foldings per period "
                      f"({f['plateau']:.0e} -> {f['reached']:.0e} d0)")
        else:
            growth = f"none over {f['periods']:.0f} periods (stays <= {f['max']:.0e} d0)"
        search = [o for o in orbits.values() if o.get("start_from") and Path(o["start_from"]).name == longest["case"]]
        orbit = "; ".join(f"{'converged' if o.get('converged') else 'not converged'}, residual "
                          f"{o.get('residual_over_d0', float('nan')):.1e} d0 in {o.get('period_maps')} maps"
                          for o in search) or "none"
        settled = longest["last"]["settled"]
        if f is not None and f["grows"]:
            kind = "sensitive dependence: no stable periodic state (a chaotic or transient wandering)"
        elif f is not None and settled:
            kind = "stable periodic state (settles; a perturbation does not grow)"
        else:
            kind = "undecided"
        out.append(f"| C1 = {d['C1']:.2f}, r0 = {d['r0']:g} ({d['engine']}, {d['nodes']}) | `{longest['case']}` "
                   f"({longest['periods']}) | {'yes' if settled else 'no'} | `{twin}` | {growth} | {orbit} | "
                   f"{kind} |")
    twinned = {b for b, _ in TWINS} | twins
    for name, o in orbits.items():
        base = Path(o["start_from"]).name if o.get("start_from") else None
        if base is None or base not in by or base in twinned:
            continue
        d = by[base]
        settled = d["last"]["settled"]
        orbit = (f"`{name}`: {'converged' if o.get('converged') else 'not converged'}, residual "
                 f"{o.get('residual_over_d0', float('nan')):.1e} d0 in {o.get('period_maps')} maps")
        out.append(f"| C1 = {d['C1']:g}, r0 = {d['r0']:g} ({d['engine']}, {d['nodes']}) | `{base}` "
                   f"({d['periods']}) | {'yes' if settled else 'no'} | (none) | (no twin) | {orbit} | "
                   f"{orbit_class(o, d)} |")
    return out


def multiplier_error(o: dict, k: int = 0) -> float:
    """The error of an orbit search's ``k``-th multiplier: the larger of its Ritz residual bound (0 for ARPACK's
    converged values) and the accuracy of the finite-difference Jacobian products themselves, measured by the
    search's translation checks (the exact neutral multipliers 1 along x and z, reported as ``neutral``'s
    deviations): a Krylov space that closes (residual bounds ~1e-50) is exact for the products, not for the map."""
    bounds = o.get("multiplier_bounds")
    b = float(bounds[k]) if bounds else 0.0
    jvp = max((float(n["deviation"]) for n in o.get("neutral") or []), default=0.0)
    return max(b, jvp)


def orbit_modes(table: dict) -> list[str]:
    """The modes of the orbit searches' multipliers (``modes``: the Ritz vectors' content, apps/orbit.mode_content):
    per multiplier its share of rigid rotation about each axis, of translation across the gap (y), of deformation,
    and the share antisymmetric under each mirror (y -> -y across the gap, z -> -z along the walls)."""
    out = ["| search | multiplier ± error | rotation about x; y; z | translation y | deformation | "
           "along grad V | antisymmetric in y | antisymmetric in z |",
           "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    any_modes = False
    for name, o in (table.get("orbits") or {}).items():
        modes = o.get("modes")
        if not modes:
            continue
        any_modes = True
        for k, (m, q) in enumerate(zip(o["multipliers"], modes)):
            z = complex(m["real"], m["imag"])
            val = f"{z.real:.4f}" + (f"{z.imag:+.4f}i" if z.imag else "")
            par = ["" if q[a] is None else f"{q[a]:.3f}" for a in ("antisymmetric_y", "antisymmetric_z")]
            out.append(f"| `{name}` | {val} ± {multiplier_error(o, k):.1e} | "
                       f"{'; '.join(f'{r:.3f}' for r in q['rotation'])} | {q['translation'][1]:.3f} | "
                       f"{q['deformation']:.3f} | {'' if q.get('volume') is None else format(q['volume'], '.1e')} | "
                       f"{par[0]} | {par[1]} |")
    if not any_modes:
        out.append("| (no search with its modes yet) | | | | | | | |")
    return out


def orbit_class(o: dict, row: dict) -> str:
    """The class of a point from its orbit search (no twin): whether the search converged next to a settled run, and
    what its multipliers say about stability. The leading multiplier decides only where its distance from the unit
    circle exceeds three of its errors (:func:`multiplier_error`: the Ritz residual bound or the Jacobian products'
    accuracy, the larger)."""
    if not o.get("converged"):
        return "undecided (no orbit found to the tolerance near the run's state)"
    on = "the settled run lies on it" if row["last"]["settled"] else "the run has not settled"
    mults = o.get("multipliers") or []
    if not mults:
        return f"periodic orbit ({on}); stability not computed"
    m = mults[0]["abs"]
    b = multiplier_error(o)
    if abs(m - 1.0) <= 3.0 * b:
        verdict = f"stability unresolved (leading multiplier {m:.4f} ± {b:.1e})"
    elif o.get("stable"):
        verdict = f"stable (leading multiplier {m:.4f})"
    else:
        verdict = f"unstable (leading multiplier {m:.4f}" + (f" ± {b:.1e})" if b else ")")
    return f"periodic orbit ({on}); {verdict}"


def bim_block(by: dict, tokens: list[str]) -> list[str]:
    """A ``<!-- walled-bim beside -->`` block: the bim rows beside the slit rows (:func:`bim_beside_slit`);
    ``<!-- walled-bim first-order -->``: the immersed boundary's extrapolation against them
    (:func:`ib_against_bim`)."""
    rows = list(by.values())
    return {"beside": bim_beside_slit, "first-order": ib_against_bim, "dt": bim_dt}[tokens[0]](rows)


def fill_blocks(text: str, by: dict) -> str:
    """``text`` with every walled block's body recomputed from the rows ``by`` (case -> described row)."""
    def body(m):
        kind, names = m.group(1), m.group(2)
        lines = {"walled-steps": steps_block, "walled-summary": summary_block, "walled-twin": twin_block,
                 "walled-bim": bim_block}[kind](by, names.split())
        return f"<!-- {kind} {names} -->\n" + "\n".join(lines) + f"\n<!-- /{kind} {names} -->"
    return BLOCK.sub(body, text)


def described(table: dict) -> dict:
    edges = {s: edge_over_r0(s) for s in (2, 3, 4, 5)}
    return {c: describe(c, r, edges) for c, r in table["rows"].items() if "error" not in r}


def page(table: dict | None = None) -> str:
    table = walled.load() if table is None else table
    edges = {s: edge_over_r0(s) for s in (2, 3, 4, 5)}
    rows = sorted((describe(c, r, edges) for c, r in table["rows"].items() if "error" not in r),
                  key=lambda d: (d["engine"], d["chi"], d["A"], d["C1"], d["r0"], d["nodes"], d["case"]))
    errors = sorted(c for c, r in table["rows"].items() if "error" in r)
    lines = ["# The walled study's tables", "",
             "Generated by `python scripts/walled_tables.py` from the packaged table `softprop/data/walled_study.json`"
             " (tests/unit/test_walled_tables.py fails when this page is stale); Δx/d0 per period, A = 4 unless "
             "stated, T1 = 87 t_R unless the case says otherwise. The protocol is the same for every row: "
             f"`paper` is the mean of periods 1-{PAPER_PERIODS} from rest (the paper's), `P5-12` the mean of periods "
             f"{WINDOW[0]}-{WINDOW[1]} with its standard error, `last 8` the mean of the last eight periods with "
             "its standard error and trend (later half minus earlier half). The standard errors treat the periods "
             "as independent; the slow shape mode correlates them, so they are lower bounds.", "",
             f"The table holds {len(table['rows'])} rows: {len(rows)} finished runs and {len(errors)} that stopped "
             f"({', '.join(f'`{c}`' for c in errors)}). Several rows are one run continued (`_long`, `_24`, `_48`, "
             f"`_40`, `_45`: the longer row repeats the shorter one's periods).", "",
             "## The resolution series (slit engine)", "",
             "At a fixed 642-node mesh the grid and the mesh are refined together only in the sense that the mesh "
             "edge in dx grows with r0; these are not continuum series. Nor is the confinement held: the channel "
             "is a whole number of nodes, so chi moves along each series (its column), and the forward v/u~ falls "
             "steeply with chi (the chi = 0.375 and 0.5 rows at r0 = 4.5 in \"Every row\"): the chi shift at r0 = "
             "6.75 and 9 moves v/u~ by about as much as the grid's own difference there. The presets hold `kV_over_kS` (kV/kS in "
             "lattice units) fixed, so the dimensionless volume stiffness kV r0/kS grows with r0 (decision 44: "
             "doubling it moves the step at r0 = 4.5 by 0.2% after period 1).", "", *resolution(rows),
             "## The mesh at a fixed grid", "",
             "The same grid, the mesh refined: the mean over the common periods from period "
             f"{WINDOW[0]} (or all common periods where fewer).", "", *mesh(rows), "",
             "## The soft side on both engines, on the same periods", "",
             "The same groups, grid (r0 = 4.5, 642 nodes), kernel and start (rest shape); the mean over the same "
             "periods of each. A ratio `difference / its error` above ~3 means the engines disagree beyond the "
             "periods' scatter. The first rows compare the lattice's shorter runs on their periods; the rows of "
             "equal length (issue 38 item 6: the lattice run as long as the slit's, from the same start, and at "
             "half the Reynolds number) compare all periods and add the long-run mean over whole cycles of the "
             "slow mode with the error of the correlated series (`walled.long_run`); a pair appears when both "
             "rows are in the table.", "", *soft_side(rows), "",
             "## The boundary-integral engine beside the slit engine", "",
             "The same point (groups, grid r0 = 4.5, box, start, waveform; bim at rkc2 0.25 t_R) on engine=bim (the "
             "slit single layer: no kernel, the volume kept by projection, docs/bim.md) and on the slit engine "
             "(the immersed boundary, peskin4). The forward v/u~ of period 1 compares the hydrodynamics of the same "
             "start; the step compares the whole method over the common periods. The slit rows of another mesh "
             "than the bim row's differ by the mesh too (its ratio on the slit engine: \"The mesh at a fixed grid\" "
             "above). A settled bim row's sem is its round-off, not its error: the error of its step is the mesh "
             "floor (`benchmarks/data/floor.json`, docs/bim.md \"The numerical floor of the engine\", at C1 = "
             "0.03, period 2): the larger of the step's spread under a 90-degree roll of the mesh and its change to "
             "the next mesh (162 -> 642 nodes), relative to the step; at the finest bim mesh (642 nodes) the "
             "change from the coarser mesh gives its own error at an order assumed 1 (the roll spread falls as the "
             "edge length). Rows at other C1 carry the C1 = 0.03 change to the next mesh relative to their step, and their "
             "own roll where it was run (C1 = 0.015: 20% of the step in period 2, as at 0.03, so the floor scales "
             "with the step rather than being an absolute size). The last "
             "column's error is that floor times slit/bim; a ratio within it does not separate the engines. The slit "
             "step's own floor (a roll or a sub-grid shift of the immersed-boundary cell moves its step by 36-61% at "
             "642 nodes, docs/slit.md \"The numerical floor\") is not in it: with both floors, no ratio of the "
             "block separates the engines by more than about one combined floor.", "",
             *bim_beside_slit(rows), "",
             "### The same mesh, scheme and step on both engines", "",
             "The bim rows beside slit rows run with the same mesh, time scheme, step, start and periods (the "
             "`slit_r45_C*_m162` cases): what differs is the hydrodynamics alone (the single layer of the "
             "membrane's force density, or the immersed boundary's kernel on the grid). A slow shape mode on one "
             "engine and none on the other at the same point is the engines' difference, not the mesh's, the "
             "scheme's or the start's.", "", *same_protocol(rows), "",
             "### The immersed boundary's first order against the boundary integral", "",
             f"Along the fixed-edge slit series (the mesh edge {edges[3] * 4.5:.2f} dx with 642 nodes at r0 = 4.5, "
             f"{edges[4] * 9.0:.2f} dx with 2562 at r0 = 9) the immersed boundary converges at first order in the grid (Mori 2008); its extrapolation "
             "through the two grids is set beside the boundary integral's value of the same point, which has no "
             "kernel. With two grids the order is assumed, not observed: the agreement of the forward v/u~ tests "
             "that assumption and the bim engine together. The step is a difference of two nearly equal strokes and "
             "is mesh-sensitive on both engines (the bim rows' mesh differs from the slit rows'): its columns are "
             "for the record, not an agreement test, until the bim rows reach the slit rows' meshes.", "",
             *ib_against_bim(rows), "",
             "## Periodic orbits found directly", "",
             "`softprop orbit` (docs/orbit.md: hookstep Newton-Krylov on the period map of the node positions, "
             "translations in x and z factored out) started from a long plain run's last state (`start_from`). "
             "A converged search gives the periodic state's step with the residual as its error and the "
             "Floquet multipliers (stable when all are inside the unit circle); a search that does not converge "
             "within its maps says that no orbit was found to the tolerance near that state.", "",
             *orbit_table(table, {d["case"]: d for d in rows}), "",
             "### What the long-time state is", "",
             "Per twinned point (issue 40's classification): does the plain run settle, does a perturbation far "
             "below every floor grow (the twin, started 1e-6 dx off: its shape difference's e-folding rate is a "
             "finite-time estimate of the largest Lyapunov exponent), and what the orbit search found. A "
             "perturbation growing exponentially over decades rules out a stable periodic state near the run. "
             "A point with an orbit search but no twin (the bim rows) is classed by the search: an orbit converged "
             "next to a settled run, stable where every multiplier lies inside the unit circle by more than three "
             "of its errors (the larger of its Ritz residual bound and the Jacobian products' accuracy, measured by "
             "the search's exact neutral translations), unstable where the leading one lies outside by as much, "
             "unresolved where it is within three errors of the circle.", "",
             *classes({d["case"]: d for d in rows}, table), "",
             "### The modes of the multipliers", "",
             "What each multiplier's mode is (the search's Ritz vectors, `multiplier_products` > 0; `modes.npz` "
             "beside its `orbit.json`), as shares of the mode's squared norm at the orbit state: a rigid rotation "
             "about z is a tilt of the cell in the flow's x-y plane, about x or y a turn out of it; a translation "
             "in y an offset across the gap (x and z are factored out of the products); the rest is deformation; "
             "'along grad V' is the mode's cosine with the enclosed volume's gradient (the bim engine keeps the "
             "volume exactly, so only a multiplier 1 can carry a volume change). "
             "A mode antisymmetric under a mirror of the state lies outside that mirror's class: a search in the "
             "symmetric class (`symmetry`), and a plain run from a symmetric start, never excite it.", "",
             *orbit_modes(table), "",
             "## The paper's protocol at the stiff end: a negative start transient", "",
             "Slit rows at C1 <= 0.03 whose 3-period mean from rest is negative (the paper's negative branch), beside"
             " their later periods:", "", *start_transient(rows), "",
             "## Runs in progress", "",
             "Committed run states short of their planned periods (`python -m benchmarks.walled_controls --case NAME "
             "--keep --out studies/walled_controls_NAME.json` resumes one); their steps so far, start transients "
             "included, are not results:", "", *in_progress(), "",
             "## Every row", "", *every_row(rows), ""]
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="exit 1 if docs/walled-tables.md or a block is stale")
    args = ap.parse_args(argv)
    table = walled.load()
    by = described(table)
    pages = {PAGE: page(table)}
    pages.update({doc: fill_blocks(doc.read_text(), by) for doc in BLOCK_PAGES if doc.exists()})
    stale = [doc for doc, text in pages.items() if not doc.exists() or doc.read_text() != text]
    if args.check:
        for doc in stale:
            print(f"{doc.relative_to(ROOT)} is stale: run python scripts/walled_tables.py", file=sys.stderr)
        return 1 if stale else 0
    for doc in stale:
        doc.write_text(pages[doc])
        print(f"wrote {doc.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
