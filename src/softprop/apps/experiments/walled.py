"""The walled RBC at the paper's T1/t_R: the paper's walled claims (Fig. 5, Fig. S1, the sickle example) tested on
the long lattice runs of the walled study (docs/lbm-log.md, "The stiff branch" and later entries).

Each of those runs takes 10-80 minutes of one core (12 periods of the half-resolution lattice at T1 = 87 t_R), too
long for ``softprop reproduce``. Their per-period steps are kept in ``softprop/data/walled_study.json``, written
from the runs' output by ``python -m benchmarks.walled_controls --table`` (each row names its case, whose
parameters are ``benchmarks/walled_controls.py``'s ``CASES``); this entry computes from those steps the settled
step of each run and tests the claims on it. It runs nothing.

The settled step of a run is the mean of its last :data:`SETTLE` periods (the earlier ones carry the start-up from
the rest shape), with their standard deviation and trend (the later half's mean minus the earlier half's); a run
is *settled* when it has at least :data:`MIN_PERIODS` periods and those steps keep one sign with a spread and a
trend below :data:`SPREAD` of their mean, and, for a long run (at least :data:`MODE_MIN_PERIODS` periods), when its
whole later half keeps one sign with a spread below :data:`SPREAD` of its mean as well (a slow mode can hold still
for eight periods: decision 40); its uncertainty counts the trend with the standard error. A run that
does not settle (the soft side, C1 >= 0.09, where a slow shape mode makes the step wander in sign) is compared
with another only where every averaged period of one lies beyond every averaged period of the other.
"""
from __future__ import annotations

import dataclasses
import json
import math
import sys
from importlib import resources
from pathlib import Path

import numpy as np

from softprop.analysis.observables import stroke_fraction
from softprop.config import RBC_LBM_GROUP_PRESETS
from softprop.engines import DEFAULT_WALLED, walled_engines
from softprop.engines import get as engine_spec
from softprop.apps.experiments.common import check, legend_outside, run_figure, save

CAPTION = ("The walled RBC at the paper's T1 = 87 t_R (half resolution r0 = 4.5, 642 nodes, A = 4, 10-24 periods "
           "per run): settled step per period against C1 at chi = 0.375 and 0.5, and the runs behind Fig. S1 and "
           "the sickle example.")
DATA = "walled_study.json"
#: no parameters: the entry reads the packaged table (a ``[walled]`` table of a reproduce config must be empty)
PARAMS: dict = {}
#: periods averaged for the settled step (the last ones)
SETTLE = 8
#: periods a run needs before it can count as settled
MIN_PERIODS = 10
#: largest standard deviation of the settled periods, relative to their mean, of a settled run
SPREAD = 0.25
#: the case parameters that may differ from the half preset for a run to be a Fig. 5 point (tau and the number of
#: periods are numerics; the T1 is the preset's 87 t_R, the box, resolution, kernel and start the preset's)
FIG5_KEYS = {"preset", "C1", "chi", "tau", "periods"}
#: the paper's protocol: the step of a walled point is the mean of its first periods from the rest shape
PAPER_PERIODS = 3
#: the small-C1 end of Fig. 5, where the paper's step is negative (the paper: C1 <= ~0.03)
SMALL_C1 = 0.03
#: the reference point of the convergence study (docs/lbm.md): its resolution series sets the error bars
REF_C1, REF_CHI = 0.03, 0.375
#: the lattice values a row keeps from its run
LATTICE_KEYS = ("Sx", "ny", "Sz", "tau", "r0", "kS", "u1", "A", "T1", "kernel", "collision", "precision", "tilt",
                "start", "y0", "subdivisions", "engine", "integrator", "dt_over_tR", "bim_alpha", "bim_grid",
                "domain", "aspect")


def table_row(row: dict) -> dict:
    """The kept form of one ``benchmarks.walled_controls`` row: its case, parameters, groups, lattice values and
    per-period results (no centre samples or shape series)."""
    if "error" in row:
        return {"case": row["case"], "params": row["params"], "error": row["error"]}
    lat = row["lattice"]
    return {"case": row["case"], "params": row["params"], "groups": row["groups"],
            "lattice": {k: lat[k] for k in LATTICE_KEYS if k in lat}, "d0": 2.0 * lat["r0"],
            "steps": row["steps"], "dx_over_d0": row["dx_over_d0"], "v_half_over_u": row["v_half_over_u"],
            "dy_over_d0": row["dy_over_d0"], "volume_change": row["volume_change"], "mlups": row.get("mlups"),
            "wall_s": row.get("wall_s"),
            **({"shape_drift": {k: sd[k] for k in ("volume_drift_per_period", "area_drift_per_period")}}
               if (sd := row.get("shape_drift")) else {})}


def load(path=None) -> dict:
    """The study's table: ``{"source": ..., "rows": {case: row}}`` (the packaged one unless ``path``)."""
    text = Path(path).read_text() if path is not None else resources.files("softprop.data").joinpath(DATA).read_text()
    return json.loads(text)


#: periods a run needs for :func:`slow_mode` and :func:`long_run` (two cycles of a mode of ~20 periods, and its
#: start), and past which :func:`settled` asks for a quiet later half
MODE_MIN_PERIODS = 30


def _one_sign_narrow(x: np.ndarray) -> bool:
    """Do the steps ``x`` keep one sign with a standard deviation below :data:`SPREAD` of their mean?"""
    return bool((np.all(x > 0) or np.all(x < 0)) and x.size > 1 and x.std(ddof=1) <= SPREAD * abs(x.mean()))


def settled(row: dict) -> dict:
    """Settled step of a row (mean and spread of its last :data:`SETTLE` periods, in d0) and q = Delta x/(u1 T1)."""
    return settled_steps(row["dx_over_d0"], {"d0": row["d0"], "u1": row["lattice"]["u1"], "T1": row["lattice"]["T1"]})


def settled_steps(steps, run: dict) -> dict:
    """:func:`settled` of given steps.

    Parameters
    ----------
    steps : array_like, shape (n,)
        Delta x / d0 per period.
    run : dict
        ``d0``, ``u1`` and ``T1`` of the run (lattice units; for q).

    Returns
    -------
    dict
        ``mean``, ``std``, ``sem``, ``trend``, ``error``, ``min``, ``max`` (d0), ``periods``, ``averaged``,
        ``settled`` and ``q`` (:func:`settled`).
    """
    dx = np.asarray(steps, float)
    last = dx[-SETTLE:] if len(dx) >= MIN_PERIODS else dx[len(dx) // 2:]
    mean = float(last.mean())
    std = float(last.std(ddof=1)) if len(last) > 1 else math.inf
    half = len(last) // 2
    # a step still rising or falling within the averaged periods: the later half's mean minus the earlier half's
    trend = float(last[half:].mean() - last[:half].mean()) if half else math.nan
    ok = (len(dx) >= MIN_PERIODS and _one_sign_narrow(last) and abs(trend) <= SPREAD * abs(mean))
    if len(dx) >= MODE_MIN_PERIODS:
        # a wandering run can hold still for SETTLE periods (slit_r45_C2_long: +0.159 over its last 8, -0.15 ..
        # +0.21 over its later half): a long run must be quiet over its later half too, else long_run speaks for it
        ok = ok and _one_sign_narrow(dx[len(dx) // 2:])
    sem = std / math.sqrt(len(last))
    # the periods are correlated (a slow mode drifts them): the uncertainty of the mean counts the trend in full
    return {"mean": mean, "std": std, "sem": sem, "trend": trend, "error": math.hypot(sem, trend),
            "min": float(last.min()), "max": float(last.max()), "periods": len(dx), "averaged": len(last),
            "settled": bool(ok), "q": stroke_fraction(mean * run["d0"], run["u1"], run["T1"])}


def _cut(s: dict, n: int) -> dict:
    """A run summary over its first ``n`` periods (settled anew; no long-run mean, which needs the whole run)."""
    if s["periods"] == n:
        return s
    dx = s["dx_over_d0"][:n]
    return {**s, **settled_steps(dx, s), "dx_over_d0": dx, "long": None}


def series_integrator(r0: float) -> str:
    """The slit engine's time integrator in the walled study's resolution series at grid ``r0``: heun below
    r0 = 9, rkc2 (0.25 t_R) from r0 = 9 (benchmarks/walled_controls.py; docs/slit.md "Time step"). A run on
    the other scheme is a numerics variant of the series point, not a point of it."""
    return "rkc2" if r0 >= 9.0 else "heun"


def _autocorrelation(x: np.ndarray, max_lag: int) -> np.ndarray:
    """The autocorrelation of ``x`` about its mean at lags 1 .. ``max_lag`` (0 for a constant series)."""
    c = x - x.mean()
    norm = float(np.dot(c, c))
    return np.array([float(np.dot(c[:-k], c[k:])) / norm if norm else 0.0 for k in range(1, max_lag + 1)])


def slow_mode(row: dict) -> dict | None:
    """The slow shape mode in a long run's steps: its period, and the step averaged over whole cycles of it.

    The period P is the lag (in flow periods) of the largest autocorrelation of the steps after its first minimum
    (lags up to half the run); the mean is over the last ``k P`` periods (``k`` whole cycles, as many as the run
    holds), with the spread of the ``k`` cycle means (the error bar of the mean over cycles) and the amplitude (half
    the range of the steps in those periods). None for a run of fewer than :data:`MODE_MIN_PERIODS` periods, or one
    whose autocorrelation has no minimum followed by a maximum within half its length (no cycle yet)."""
    dx = np.asarray(row["dx_over_d0"], float)
    n = dx.size
    if n < MODE_MIN_PERIODS:
        return None
    ac = _autocorrelation(dx, n // 2)  # ac[j]: lag j + 1; all 0 for a constant run (no minimum: None)
    lo = next((j for j in range(1, ac.size - 1) if ac[j] < 0 and ac[j] <= ac[j - 1] and ac[j] <= ac[j + 1]), None)
    if lo is None:
        return None
    hi = lo + 1 + int(np.argmax(ac[lo + 1:]))  # the largest correlation after the minimum (noise makes small bumps)
    if ac[hi] <= 0:  # no return of the correlation: no cycle (noise or a drift)
        return None
    P = hi + 1
    k = n // P
    tail = dx[n - k * P:]
    means = tail.reshape(k, P).mean(axis=1)
    return {"period": int(P), "cycles": int(k), "mean": float(tail.mean()),
            "spread": float(means.std(ddof=1)) if k > 1 else math.nan, "cycle_means": means.tolist(),
            "amplitude": float(0.5 * np.ptp(tail)), "std": float(tail.std(ddof=1)),
            "autocorrelation_min": float(ac[lo]), "autocorrelation_max": float(ac[hi])}


def long_run(row: dict) -> dict | None:
    """The step of a long run (at least :data:`MODE_MIN_PERIODS` periods) averaged over its slow wandering: over
    whole cycles of its :func:`slow_mode` where it has one, else over all periods after the first quarter (the
    start transient), with the standard error of a correlated series, std * sqrt(tau_int / n) (tau_int: the
    integrated autocorrelation time in periods, summed to the first negative correlation). None for a shorter
    run."""
    dx = np.asarray(row["dx_over_d0"], float)
    if dx.size < MODE_MIN_PERIODS:
        return None
    mode = slow_mode(row)
    tail = dx[dx.size - mode["cycles"] * mode["period"]:] if mode else dx[dx.size // 4:]
    tau = 1.0
    for r in _autocorrelation(tail, tail.size // 2 - 1):
        if r <= 0:
            break
        tau += 2.0 * r
    std = float(tail.std(ddof=1))
    return {"mean": float(tail.mean()), "error": std * math.sqrt(tau / tail.size), "std": std,
            "averaged": int(tail.size), "tau_int": tau, "mode": mode}


def _summary(case: str, row: dict) -> dict:
    g, lat = row["groups"], row["lattice"]
    return {"case": case, "engine": engine_of(row), "C1": g["C1"], "chi": g["chi"], "T1_over_tR": g["T1_over_tR"],
            "Re": g.get("Re"), "A": lat["A"], "r0": lat["r0"], "tau": lat.get("tau"), "kernel": lat.get("kernel"),
            "subdivisions": lat.get("subdivisions"), "integrator": lat.get("integrator"),
            "box": [g["box_x"], g["box_z"]], "d0": row["d0"],
            "grid": [lat.get("Sx"), lat.get("ny"), lat.get("Sz")],
            "u1": lat["u1"], "T1": lat["T1"], "dx_over_d0": row["dx_over_d0"], "wall_s": row.get("wall_s"),
            "long": long_run(row), **settled(row)}


_UNSET = object()


def engine_of(row: dict) -> str:
    """The hydrodynamic engine of a table row (rows written before the slit engine existed are lattice rows)."""
    return row["lattice"].get("engine") or row["params"].get("engine") or DEFAULT_WALLED


def _pick(rows: list[dict]) -> dict:
    """One run per point: the longest (then the first case name)."""
    return sorted(rows, key=lambda r: (-r["periods"], r["case"]))[0]


def _near(a: float, b: float, rel: float = 0.02) -> bool:
    return abs(a - b) <= rel * abs(b)


def points(params: dict) -> list:
    return []  # the study's runs are hours of CPU: their table is packaged (module docstring)


def extrapolate(series: list[dict]) -> dict | None:
    """The continuum value of a resolution series (settled steps at three or more r0, or two): a fit
    step = s_inf + b / r0^2 (second order, the order of both engines' grids) through every point, with the
    uncertainty the larger of the fit's standard error and the finest point's distance from s_inf; with two points
    the finest value, its uncertainty the difference of the two. ``monotone``: whether the steps rise or fall
    steadily with r0 (if not, the grids are outside the asymptotic range and the estimate is a bracket, not an
    extrapolation). None below two points."""
    pts = sorted(series, key=lambda s: s["r0"])
    if len(pts) < 2:
        return None
    r0 = np.array([s["r0"] for s in pts])
    y = np.array([s["mean"] for s in pts])
    # a series that rises and falls with r0 is outside the asymptotic range, where no fit order is justified: said
    # with the estimate (its error, at least the finest run's distance from the fit, stays conservative)
    d = np.diff(y)
    monotone = bool(np.all(d >= 0) or np.all(d <= 0))
    if len(pts) == 2:
        return {"value": float(y[-1]), "error": float(abs(y[-1] - y[-2])), "r0": r0.tolist(), "method": "finest",
                "monotone": monotone}
    X = np.vstack([np.ones_like(r0), r0**-2.0]).T
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    dof = len(pts) - 2
    cov = np.linalg.inv(X.T @ X) * (float(resid @ resid) / dof if dof else 0.0)
    err = max(math.sqrt(cov[0, 0]), abs(y[-1] - coef[0]))
    return {"value": float(coef[0]), "error": float(err), "r0": r0.tolist(), "method": "fit 1/r0^2",
            "monotone": monotone}


def _block(runs: dict, params: dict, base: dict, numerics: set, engine: str) -> dict:
    """Fig. 5, the resolution series, the numerics variants at one grid (kernel, mesh, integrator: ``variants``,
    each beside its series run over their common periods), Fig. S1 (both ways), the A = 1 controls and the sickle
    example from the runs ``runs`` (case -> summary) of one engine; ``params`` the cases' parameters, ``base`` the
    engine's base parameters, ``numerics`` the keys a Fig. 5 point may set besides :data:`FIG5_KEYS` (the engine's
    numerics)."""
    half = {c: s for c, s in runs.items() if params[c].get("preset") == "half"}
    preset = RBC_LBM_GROUP_PRESETS["half"]
    # what each case sets beyond its base parameters and the preset (by value: a case may override a base key,
    # or give the preset's own value, e.g. r0 = 4.5, explicitly)
    keys = {c: {k for k, v in params[c].items() if base.get(k, _UNSET) != v and preset.get(k, _UNSET) != v}
            for c in half}
    f5_keys = FIG5_KEYS | numerics
    fig5: dict[str, list] = {}
    for c, s in half.items():
        if keys[c] <= f5_keys and s["A"] == 4.0:
            fig5.setdefault(f"{s['chi']:.3f}", []).append(s)
    for chi, pts in fig5.items():
        by_c1: dict[float, list] = {}
        for s in pts:
            by_c1.setdefault(round(s["C1"], 6), []).append(s)
        fig5[chi] = [_pick(v) for _, v in sorted(by_c1.items())]
    # the resolution series (642 nodes, the preset's kernel, the grid spacing r0 changed) at each C1 of the
    # reference chi; the one at the reference C1 sets the error bars of the Fig. 5 steps
    series: dict[str, list] = {}
    for c, s in half.items():
        if keys[c] <= f5_keys | {"r0"} and s["A"] == 4.0 and abs(s["chi"] - REF_CHI) < 0.015 \
                and s.get("integrator") in (None, series_integrator(s["r0"])):
            series.setdefault(f"{s['C1']:.4g}", []).append(s)
    resolution_by_c1 = {}
    for c1, pts in sorted(series.items(), key=lambda kv: float(kv[0])):
        by_r0: dict[float, list] = {}
        for s in pts:
            by_r0.setdefault(s["r0"], []).append(s)
        picked = [_pick(v) for _, v in sorted(by_r0.items())]
        if len(picked) > 1:
            resolution_by_c1[c1] = {"runs": picked,
                                    "continuum": extrapolate([s for s in picked if s["settled"]])}
    ref = resolution_by_c1.get(f"{REF_C1:.4g}", {"runs": []})["runs"]
    resolution = [s for s in ref if s["settled"]]
    # the numerics at one grid: a run that changes only the kernel, the mesh (subdivisions) or the time integrator
    # of a series point, beside that point's run cut to the same periods (the start transient lasts ~25 periods at
    # C1 = 0.03: a 12-period variant is compared with the first 12 periods of a 48-period run, not with its end)
    variants = []
    for c, s in sorted(half.items()):
        if not keys[c] <= f5_keys | {"r0", "kernel", "subdivisions"} or s["A"] != 4.0 \
                or abs(s["chi"] - REF_CHI) >= 0.015:
            continue
        # the series run at its C1 and r0 with every other setting (tau, dt, ...) equal: only the numerics of
        # NUMERICS_KEYS may differ
        rest = {k: params[c][k] for k in keys[c] - set(NUMERICS_KEYS) - {"periods"}}
        base_runs = [p for p in series.get(f"{s['C1']:.4g}", []) if p["r0"] == s["r0"]
                     and {k: params[p["case"]][k] for k in keys[p["case"]] - set(NUMERICS_KEYS) - {"periods"}} == rest]
        if not base_runs:
            continue
        b = _pick(base_runs)
        changed = [k for k in NUMERICS_KEYS if _numerics_text(s, k) != _numerics_text(b, k)]
        if changed:
            n = min(s["periods"], b["periods"])
            variants.append({"variant": _cut(s, n), "base": _cut(b, n), "changed": changed, "periods": n})
    # Fig. S1 at one T1: the 2x stiffer cell (C1 / 2) at the soft cell's T1 (twice its own T1/t_R), same u1
    one_t1 = []
    for c, s in half.items():
        if keys[c] <= f5_keys | {"T1_over_tR"} and s["A"] == 4.0:
            soft = [p for p in fig5.get(f"{s['chi']:.3f}", []) if _near(p["C1"], 2 * s["C1"])
                    and _near(s["T1_over_tR"], 2 * p["T1_over_tR"])]
            if soft:
                one_t1.append({"soft": soft[0], "stiff": s})
    # each cell at its own T1/t_R (the pair of Fig. 5 points C1 and C1 / 2)
    own_t1 = []
    for chi, pts in fig5.items():
        for s in pts:
            soft = [p for p in pts if _near(p["C1"], 2 * s["C1"])]
            if soft:
                own_t1.append({"soft": soft[0], "stiff": s})
    controls = []
    for c, s in half.items():
        if s["A"] == 1.0 and keys[c] <= f5_keys | {"A"}:
            ref_pts = [p for p in fig5.get(f"{s['chi']:.3f}", []) if _near(p["C1"], s["C1"])]
            if ref_pts:
                controls.append({"A1": s, "A4": ref_pts[0]})
    return {"fig5": fig5, "resolution": resolution, "resolution_by_C1": resolution_by_c1, "figS1_one_T1": one_t1,
            "figS1_own_T1": own_t1, "variants": variants, "controls": controls,
            "sickle": _sickle(half, keys, f5_keys, engine)}


def engine_labels() -> dict[str, str]:
    """The engines of the table, in the order the report lists them (the registry's walled ones), with their
    labels."""
    return {n: engine_spec(n).label for n in walled_engines()}


def assemble(params: dict, results: list, path=None) -> dict:
    data = load(path)
    ok = {c: r for c, r in data["rows"].items() if "error" not in r}
    runs = {c: _summary(c, r) for c, r in ok.items()}
    bases = data.get("bases", {DEFAULT_WALLED: data.get("base", {})})
    engines = {}
    for eng in engine_labels():
        mine = {c: s for c, s in runs.items() if s["engine"] == eng}
        if mine:
            # the slit engine's numerics: its scheme and step (its base is the engine alone)
            numerics = set(engine_spec(eng).numerics_keys)
            engines[eng] = _block(mine, {c: ok[c]["params"] for c in mine}, bases.get(eng, {}), numerics, eng)
    return {"figure": "walled", "caption": CAPTION, "source": data.get("source", ""), "runs": runs,
            "engines": engines, "table": _table(runs)}


def _sickle(half: dict, keys: dict, f5_keys: set, engine: str = DEFAULT_WALLED) -> dict | None:
    """The paper's example (softprop.apps.sorting.PAPER_EXAMPLE) from the runs at each cell's (C1, T1/t_R), if any."""
    from softprop.apps.sorting import PAPER_EXAMPLE, PAPER_EXAMPLE_PROGRESS_MM, Study, plan, regimes

    study = Study.from_inputs(**PAPER_EXAMPLE)
    regs, _ = regimes(study)
    found = []
    for reg in regs:
        cand = [s for c, s in half.items() if keys[c] <= f5_keys | {"T1_over_tR"} and s["A"] == reg.A
                and _near(s["C1"], reg.C1) and _near(s["T1_over_tR"], reg.T1_over_tR)
                and abs(s["chi"] - reg.chi) < 0.01]
        if not cand:
            return None
        found.append(_pick(cand))
    # the step a cell's progress is planned on: settled, or a long run's mean over its wandering (decision 39)
    used = [_long_or_settled(s) or s for s in found]

    def basis(s, u) -> dict:
        what = ("its settled step (the mean of its last periods)" if s["settled"] else
                "its long-run mean over the wandering (decision 39)" if u is not s else
                f"the mean of its last {s['averaged']} periods, not settled")
        return {"kind": "the walled study's table", "rows": [s["case"]], "engine": engine, "settled": s["settled"],
                "q_of": what, "periods": s["periods"]}

    results = [{"params": {"u1": s["u1"], "T1": s["T1"], "A": s["A"]}, "d0": s["d0"], "dx_over_d0": u["mean"],
                "dx": [d * s["d0"] for d in s["dx_over_d0"]], "chi": s["chi"], "T1_over_tR": s["T1_over_tR"],
                "wall_s": s["wall_s"], "settled": bool(s["settled"]),
                "q_uncertainty": stroke_fraction(u["error"] * s["d0"], s["u1"], s["T1"]),
                "uncertainty_reason": ("the settled mean's error (standard error and trend)" if u is s else
                                       "the long-run mean's error"), "basis": basis(s, u)}
               for s, u in zip(found, used)]
    p = plan(study, results=results, method=engine, preset="half")
    label = engine_labels()[engine]
    p = dataclasses.replace(p, source=f"walled study ({label} engine, each cell at its own T1/t_R; the "
                                      f"mean of its last {SETTLE} periods, or of a long run's periods after its "
                                      "start)")
    return {"runs": found, "progress_mm": {c["name"]: c["progress_m"] * 1e3 for c in p.cells},
            "paper_progress_mm": PAPER_EXAMPLE_PROGRESS_MM, "plan": p.as_dict()}


def _table(runs: dict) -> str:
    head = (f"{'case':24s} {'engine':7s} {'C1':>6s} {'chi':>5s} {'A':>3s} {'T1/tR':>5s} {'r0':>5s} {'kernel':>8s} "
            f"{'nodes':>5s} {'per':>3s} {'step/d0 (last)':>15s} {'std':>8s} {'trend':>8s} {'q %':>7s}  settled")
    lines = [head]
    for c, s in sorted(runs.items(), key=lambda kv: (kv[1]["engine"], kv[1]["chi"], kv[1]["A"], kv[1]["C1"],
                                                    kv[1]["r0"], kv[0])):
        nodes = mesh_nodes(s)
        lines.append(f"{c:24s} {engine_labels().get(s['engine'], s['engine']):7s} {s['C1']:6.3f} {s['chi']:5.3f} "
                     f"{s['A']:3g} {s['T1_over_tR']:5.0f} {s['r0']:5.3g} {s.get('kernel') or 'peskin4':>8s} "
                     f"{nodes:5d} {s['periods']:3d} {s['mean']:+15.5f} {s['std']:8.5f} {s['trend']:+8.5f} "
                     f"{100 * s['q']:+7.3f}  {'yes' if s['settled'] else 'no'}")
    return "\n".join(lines)


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


def _step(s: dict) -> str:
    text = (f"{s['mean']:+.4f} +- {s['std']:.4f}" + ("" if s["settled"] else
                                                     f" (not settled: {s['min']:+.3f} to {s['max']:+.3f})"))
    lg = s.get("long")
    if lg is not None and not s["settled"]:
        m = lg["mode"]
        over = (f"{m['cycles']} cycles of its {m['period']}-period slow mode" if m else
                f"periods {s['periods'] - lg['averaged'] + 1}-{s['periods']}")
        text += f"; long-run {lg['mean']:+.4f} +- {lg['error']:.4f} over {over}"
    return text


def _long_or_settled(s: dict) -> dict | None:
    """A run's step as a (mean, error) to compare: the settled one, else the long-run mean of a long run."""
    if s["settled"]:
        return s
    lg = s.get("long")
    return {**s, "mean": lg["mean"], "error": lg["error"], "settled": True} if lg is not None else None


def _larger(a: dict, b: dict) -> bool:
    """``a``'s settled step exceeds ``b``'s by more than twice their combined uncertainty (standard error and
    trend, :func:`settled`)."""
    return a["mean"] - b["mean"] > 2.0 * math.hypot(a["error"], b["error"])


def _all(verdicts: list) -> bool | None:
    """A claim over several pairs: no where any pair says no, yes where every decided pair says yes (at least
    one), else undecided."""
    if any(v is False for v in verdicts):
        return False
    return True if any(v is True for v in verdicts) else None


def _ahead(a: dict, b: dict) -> bool | None:
    """Does ``a`` step further than ``b``? Between settled runs: yes or no where one exceeds the other by more than
    twice the combined uncertainty; otherwise only where the averaged periods' ranges do not overlap (every period
    of one beyond every period of the other); else undecided (None)."""
    la, lb = _long_or_settled(a), _long_or_settled(b)
    if la is not None and lb is not None:
        # settled, or averaged over a long run's wandering: a difference within twice the combined uncertainty
        # decides nothing
        return True if _larger(la, lb) else False if _larger(lb, la) else None
    if a["min"] > b["max"]:
        return True
    if a["max"] < b["min"]:
        return False
    return None


#: largest relative change of the step that a change of kernel, mesh or integrator at one grid may make for the
#: step to count as independent of it (at two standard errors of the paired difference: decision 47)
NUMERICS_TOLERANCE = 0.05


def paired_difference(a: dict, b: dict) -> dict | None:
    """The difference of run ``a`` from run ``b`` over the same periods, paired period by period (the start
    transient both share cancels): ``rel`` = mean(a_k - b_k) / |mean(b)| and ``err``, the standard error of that
    mean relative to |mean(b)|; None where ``b``'s mean is not resolved from zero (within two of its standard
    errors: a relative difference is undefined there) or fewer than two periods are shared."""
    da, db = np.asarray(a["dx_over_d0"], float), np.asarray(b["dx_over_d0"], float)
    n = min(da.size, db.size)
    if n < 2:
        return None
    d, base = da[:n] - db[:n], db[:n]
    scale = abs(base.mean())
    if scale == 0 or scale <= 2 * base.std(ddof=1) / math.sqrt(n):
        return None
    return {"rel": float(d.mean() / scale), "err": float(d.std(ddof=1) / math.sqrt(n) / scale), "periods": n}


def _same_step(a: dict, b: dict) -> bool | None:
    """Do two runs over the same periods step alike (decision 47, which retires decision 42's per-period 10%
    band)? From their paired difference (:func:`paired_difference`): yes where it is within
    :data:`NUMERICS_TOLERANCE` of ``b``'s mean at two standard errors, no where it lies beyond that at two standard
    errors, else undecided (None); undecided too where ``b``'s mean is not resolved from zero."""
    pd = paired_difference(a, b)
    if pd is None:
        return None
    if abs(pd["rel"]) + 2 * pd["err"] <= NUMERICS_TOLERANCE:
        return True
    if abs(pd["rel"]) - 2 * pd["err"] > NUMERICS_TOLERANCE:
        return False
    return None


#: the numerics a run may change at one grid (:func:`_block`'s variants), in the order they are named
NUMERICS_KEYS = ("kernel", "subdivisions", "integrator")


def _numerics_text(s: dict, key: str) -> str:
    """A run's kernel, membrane mesh (``subdivisions``) or time integrator (lattice runs: none) in words."""
    if key == "kernel":
        return f"kernel {s.get('kernel') or 'peskin4'}"
    if key == "integrator":
        return f"integrator {s.get('integrator') or 'none (lattice)'}"
    return f"{mesh_nodes(s)} membrane nodes"


def mesh_nodes(s: dict) -> int:
    """Membrane nodes of a run summary's mesh: an icosphere of ``subdivisions`` (10 4^n + 2; the presets' 3, 642
    nodes, where unset)."""
    sub = s.get("subdivisions")
    return 10 * 4 ** sub + 2 if sub is not None else 642


#: largest relative uncertainty of a converged continuum step (the converged-walled-study issue's 5%)
CONVERGED = 0.05


def checks(res: dict) -> list:
    """The paper's walled claims, tested on each engine's runs (labelled by engine), and the resolution series."""
    out = []
    for eng, blk in res["engines"].items():
        out += _engine_checks(blk, engine_labels()[eng])
    return out


def _engine_checks(res: dict, label: str) -> list:
    out = []
    f5 = res["fig5"]
    pts = [s for chi in sorted(f5) for s in f5[chi]]
    settled_pts = [s for s in pts if s["settled"]]
    def mark(s):
        return "" if s["settled"] else "~" if s.get("long") else "?"

    obs = "; ".join(f"chi {chi}: " + ", ".join(f"{s['C1']:.3g}: {(_long_or_settled(s) or s)['mean']:+.4f}{mark(s)}"
                                               for s in f5[chi]) for chi in sorted(f5))
    # the sign is tested where the step settles (the soft side wanders in sign: no sign to test there)
    out.append(check(f"[{label}] Fig. 5: Delta x < 0 at small C1 (the negative branch; '?': the run does not "
                     "settle; '~': a long run's mean over its wandering)", obs or "no runs",
                     any(s["mean"] < 0 for s in settled_pts) if settled_pts else None))
    # the paper's own protocol (3 periods from the rest shape, averaged): the start transient, not a periodic state
    early = [s for s in pts if len(s["dx_over_d0"]) >= PAPER_PERIODS]
    paper_mean = {id(s): float(np.mean(s["dx_over_d0"][:PAPER_PERIODS])) for s in early}
    branches = []
    for chi in sorted(f5):
        small = sorted((s for s in f5[chi] if s in early and s["C1"] <= SMALL_C1), key=lambda s: s["C1"])
        if small:
            signs = [paper_mean[id(s)] < 0 for s in small]
            # a branch: negative from the smallest C1 up to a sign change, positive above it (no return)
            k = signs.index(False) if False in signs else len(signs)
            branches.append(bool(k > 0 and not any(signs[k:])))
    out.append(check(f"[{label}] Fig. 5 under the paper's protocol (the mean of periods 1-{PAPER_PERIODS} from rest): "
                     f"Delta x < 0 at small C1 (from the smallest C1 up to one sign change, at C1 <= {SMALL_C1:g}, "
                     "at every chi; a start transient where the settled step is positive)",
                     "; ".join(f"chi {s['chi']:.3g}, C1 {s['C1']:.3g}: {paper_mean[id(s)]:+.4f}"
                               for s in early) or "no runs",
                     all(branches) if branches else None))
    pairs = []
    chis = sorted(f5)
    for a in f5[chis[0]] if len(chis) > 1 else []:
        for b in f5[chis[-1]]:
            if _near(a["C1"], b["C1"]) and a["settled"] and b["settled"]:
                pairs.append((a, b))
    out.append(check(f"[{label}] Fig. 5: |Delta x| larger at chi = 0.38 than at chi = 0.5 (at equal C1)",
                     "; ".join(f"C1 {a['C1']:.3g}: {abs(a['mean']):.4f} vs {abs(b['mean']):.4f} "
                               f"(q {100 * a['q']:.3f}% vs {100 * b['q']:.3f}%)" for a, b in pairs) or "no pairs",
                     _all([_ahead({**a, "mean": abs(a["mean"])}, {**b, "mean": abs(b["mean"])}) for a, b in pairs])))
    for what, key in (("at one T1 (the paper's set-up; the stiff cell at twice its T1/t_R)", "figS1_one_T1"),
                      ("at each cell's own T1/t_R (per period)", "figS1_own_T1")):
        prs = res[key]
        obs = "; ".join(f"chi {p['soft']['chi']:.3g}, C1 {p['soft']['C1']:.3g} vs {p['stiff']['C1']:.3g}: "
                        f"{_step(p['soft'])} vs {_step(p['stiff'])} (q {100 * p['soft']['q']:.3f}% vs "
                        f"{100 * p['stiff']['q']:.3f}%)" for p in prs) or "no pairs"
        out.append(check(f"[{label}] Fig. S1 {what}: soft RBCs progress further than 2x stiffer ones", obs,
                         _all([_ahead(p["soft"], p["stiff"]) for p in prs])))
    sk = res.get("sickle")
    claim = f"[{label}] sickle example: healthy cells progress further than sickle cells (paper: 3.6 vs 1.3 mm)"
    if sk is None:
        out.append(check(claim, "no walled runs at the example's groups", None))
    else:
        h, s = sk["runs"]
        mm = sk["progress_mm"]
        def basis(r):  # what a cell's progress is planned on (_sickle)
            return ("settled step" if r["settled"] else "long-run mean" if r.get("long")
                    else f"last {r['averaged']} periods, not settled")
        out.append(check(claim, f"{mm['healthy']:.2f} mm vs {mm['sickle']:.2f} mm after 250 s, planned on the "
                                f"{basis(h)} and the {basis(s)} (steps {_step(h)} and {_step(s)} d0 per period)",
                         _ahead(h, s)))
    for c in res["controls"]:
        a1, a4 = c["A1"], c["A4"]
        l1, l4 = _long_or_settled(a1) or a1, _long_or_settled(a4) or a4
        out.append(check(f"[{label}] A = 1 at C1 = {a4['C1']:.3g} (symmetric flow): no net step, |Delta x(A=1)| << "
                         "Delta x(A=4)", f"{_step(a1)} vs {_step(a4)}",
                         abs(l1["mean"]) + 2 * l1["error"] < 0.1 * abs(l4["mean"])))
    for v in res.get("variants", []):
        a, b = v["variant"], v["base"]
        what = " and ".join(_numerics_text(a, k) for k in v["changed"])
        was = " and ".join(_numerics_text(b, k) for k in v["changed"])
        pd = paired_difference(a, b)
        obs = (f"{_step(a)} vs {_step(b)} (`{b['case']}`) over the same {v['periods']} periods"
               + (f"; paired difference {100 * pd['rel']:+.1f}% +- {100 * pd['err']:.1f}%" if pd else
                  "; the base's mean is not resolved from zero"))
        out.append(check(f"[{label}] numerics at C1 = {a['C1']:.3g}, r0 = {a['r0']:g}: {what} instead of {was} "
                         f"changes the step by at most {100 * NUMERICS_TOLERANCE:.0f}% at two standard errors of "
                         "the paired difference (the numerics, not a claim of the paper)", obs, _same_step(a, b)))
    for c1, ser in res["resolution_by_C1"].items():
        cont = ser["continuum"]
        obs = ", ".join(f"r0 {s['r0']:g}: {_step(s)}" for s in ser["runs"])
        if cont is not None:
            obs += (f"; continuum {cont['value']:+.4f} +- {cont['error']:.4f} ({cont['method']}, "
                    f"{100 * cont['error'] / abs(cont['value']):.0f}%"
                    + ("" if cont["monotone"] else "; not monotonic in r0: outside the asymptotic range") + ")")
        out.append(check(f"[{label}] resolution at C1 = {c1}: the settled step converged within "
                         f"{100 * CONVERGED:.0f}% (the numerics, not a claim of the paper)", obs,
                         cont["error"] <= CONVERGED * abs(cont["value"]) if cont is not None else None))
    return out


def markers() -> dict[str, dict]:
    """Marker per engine in the figure (filled: settled; open: not settled, bar = the range of its periods)."""
    return {n: engine_spec(n).markers for n in walled_engines()}


def plot(res: dict, out_dir) -> list[Path]:
    """walled.png/pdf: :func:`figure` saved."""
    return save(figure(res), out_dir, "walled")


def error_bar_text(spread: dict) -> str:
    """What the error bars of the walled figure are, in words (``spread``: per engine label, the (lowest, highest)
    step over the resolution series relative to the reference r0 = 4.5, or None where the engine has no series)."""
    lines = ["Error bars: filled markers (settled runs): the standard deviation of the step over the averaged "
             "periods;", "open markers (not settled): the lowest to the highest step of those periods."]
    for lab, lohi in spread.items():
        if lohi is not None:
            lines.append(f"{lab}, chi = 0.375: widened to at least the step's spread over the grid resolutions "
                         f"({lohi[0]:.2f} to {lohi[1]:.2f} times the r0 = 4.5 value).")
    return "\n".join(lines)


def figure(res: dict):
    """The walled study's figure (a matplotlib ``Figure``): the settled step per period against C1 in d0 and in
    q = Delta x / (u1 T1), per engine and confinement, and the step against the grid spacing (resolution)."""
    from softprop.apps.experiments.common import subplots

    fig, ax = subplots(1, 3, figsize=(14, 4.6))
    spread: dict = {}
    for eng, blk in res["engines"].items():
        res_pts = blk["resolution"]
        # the lattice's resolution spread at the reference point, as a relative error bar of its chi = 0.375 points
        if len(res_pts) > 1:
            ref = [s for s in res_pts if abs(s["r0"] - 4.5) < 1e-9]
            ref = ref[0]["mean"] if ref else res_pts[0]["mean"]
            lo, hi = min(s["mean"] for s in res_pts) / ref, max(s["mean"] for s in res_pts) / ref
        else:
            lo = hi = 1.0
        spread[engine_labels()[eng]] = (lo, hi) if hi > lo else None
        for chi, style in markers()[eng].items():
            pts = blk["fig5"].get(chi, [])
            for panel in (0, 1):
                for ok in (True, False):
                    sel = [s for s in pts if s["settled"] == ok]
                    if not sel:
                        continue
                    # the second panel in q: Delta x/d0 times each run's d0/(u1 T1)
                    scale = np.array([1.0 if panel == 0 else stroke_fraction(s["d0"], s["u1"], s["T1"])
                                      for s in sel])
                    y = np.array([s["mean"] for s in sel]) * scale
                    if ok:
                        err = np.array([s["std"] for s in sel]) * scale
                        if chi == "0.375" and hi > lo:
                            err = np.vstack([np.maximum(err, y * (1 - lo)), np.maximum(err, y * (hi - 1))])
                    else:
                        err = np.vstack([(y - np.array([s["min"] for s in sel]) * scale).clip(0),
                                         (np.array([s["max"] for s in sel]) * scale - y).clip(0)])
                    r0s = sorted({s["r0"] for s in sel})
                    ax[panel].errorbar([s["C1"] for s in sel], y, yerr=err, fmt=style[1], color=style[0],
                                       mfc=style[0] if ok else "none", capsize=3,
                                       label=f"{engine_labels()[eng]}, chi = {float(chi):.3g}, r0 = "
                                             + "/".join(f"{r:g}" for r in r0s)
                                             + ("" if ok else ", not settled (range)"))
        # the resolution series: step against 1/r0^2 (second order: a straight line), with the continuum value
        for i, (c1, ser) in enumerate(blk["resolution_by_C1"].items()):
            color = f"C{i}"
            h = np.array([s["r0"] ** -2.0 for s in ser["runs"]])
            y = np.array([s["mean"] for s in ser["runs"]])
            lo_b = y - np.array([s["min"] for s in ser["runs"]])
            hi_b = np.array([s["max"] for s in ser["runs"]]) - y
            ax[2].errorbar(h, y, yerr=np.vstack([lo_b.clip(0), hi_b.clip(0)]), fmt=markers()[eng]["0.375"][1] + "-",
                           color=color, mfc=color if engine_spec(eng).filled else "none", capsize=3,
                           label=f"{engine_labels()[eng]}, C1 = {c1}")
            cont = ser["continuum"]
            if cont is not None:
                ax[2].errorbar([0.0], [cont["value"]], yerr=[cont["error"]], fmt="*", color=color, ms=10,
                               capsize=3)
    for a, lab in zip(ax[:2], (r"$\Delta x / d_0$ per period (mean of the settled periods)",
                               r"$q = \Delta x / (u_1 T_1)$")):
        a.axhline(0, color="gray", lw=0.5)
        a.set_xscale("log")
        a.set_xlabel(r"$C_1$")
        a.set_ylabel(lab)
    fig.suptitle(r"Walled RBC, $T_1 = 87\,t_R$, $A = 4$: net step per period against $C_1$ (left: in $d_0$; "
                 r"middle: as $q$), and against the grid spacing (right)", fontsize=9)
    ax[0].set_title(error_bar_text(spread), fontsize=6.5, loc="left")
    ax[2].axhline(0, color="gray", lw=0.5)
    ax[2].set_xlabel(r"$1 / r_0^2$ (grid spacing$^2$ / cell radius$^2$)")
    ax[2].set_ylabel(r"$\Delta x / d_0$ per period")
    ax[2].set_title("Resolution series at chi = 0.375 (642 membrane nodes): bars, the lowest to the highest step\n"
                    "of the averaged periods; star: the continuum estimate (r0 -> infinity) with its uncertainty",
                    fontsize=6.5, loc="left")
    legend_outside(ax[2])
    ax[1].legend(fontsize=6)
    return fig
