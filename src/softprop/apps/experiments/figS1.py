"""Supplement Fig. S1: four RBCs on the channel axis, 1 and 3 soft (kS), 2 and 4 stiff (2 kS); the soft ones
progress further. Paper: x0 = 0, 31.5, 63.5, 95.5 in Sx = 128, u1 = 2.4e-3, u2 = -6e-4 (A = 4); the quick
preset halves every length (Sx = 64, 2w = 24, r0 = 4.5).

As in the paper only kS differs between the cells (the area and volume moduli are the same), and all four share
one T1: the stiff cells are at twice the soft cells' T1/t_R (both are reported). The claim is judged on the
progress per period (x_c at the end of a period minus at its start), not on the maxima of panel b, which
include the forward stroke."""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from softprop.apps.experiments.common import check, legend_outside, run_figure, save

CAPTION = ("LBM simulation of four RBCs with two elasticities: a) positions x_c(t), b) their maxima minus the "
           "initial position, in units of d0.")


def _setup(values: dict, quick: bool):
    from softprop.config import resolve_rbc_lbm as resolve

    values = {"preset": "quick" if quick else "paper", "u1": 2.4e-3, "A": 4.0, **values}
    if quick:
        values.setdefault("Sx", 64)
    cfg = resolve(values)
    x0 = [v * cfg.Sx / 128 for v in (0.0, 31.5, 63.5, 95.5)]
    kS = [cfg.kS, 2 * cfg.kS, cfg.kS, 2 * cfg.kS]  # 1.30376e-3 = 2 x 6.51879e-4 in the paper
    return cfg, x0, kS


def _period_progress(t, rel, T: float, periods: int) -> list[list[float]]:
    """(x_c - x_0)/d0 at the end of each period minus at its start, per cell; from samples that include the
    period ends (the sample grid is uniform with an integer number of samples per period)."""
    ends = [int(np.argmin(np.abs(t - p * T))) for p in range(periods + 1)]
    return [(rel[ends[p + 1]] - rel[ends[p]]).tolist() for p in range(periods)]


def _resolve(values: dict, quick: bool = True) -> dict:
    cfg, x0, kS = _setup(values, quick)
    # kalpha_list keys the cells' moduli completely (results computed with kalpha scaled with kS are not reused)
    return {"model": "rbc-suspension", **cfg.as_dict(), "x0": x0, "kS_list": kS, "kalpha_list": [cfg.kalpha] * 4}


def suspension_point(values: dict, quick: bool = True) -> dict:
    """Four RBCs on the axis (1, 3 soft; 2, 4 stiff) in the walled LBM channel; positions and maxima per period."""
    from softprop.core.loop import run
    from softprop.core.state import DriverOptions
    from softprop.engines.lbm import make
    from softprop.models.particles.rbc import red_blood_cell
    from softprop.models.particles.suspension import Suspension

    cfg, x0, kS = _setup(values, quick)
    # the paper changes kS only (its parameter list: kS = 6.51879e-4 and 1.30376e-3, one kalpha)
    types = [red_blood_cell(r0=cfg.r0, a=0.5, kS=k, kalpha=cfg.kalpha, kB=cfg.kB, kV=cfg.kV,
                            subdivisions=cfg.subdivisions) for k in kS]
    susp = Suspension(types, [(x + cfg.r0, 0.0, 0.5 * cfg.Sz) for x in x0])
    t0 = time.perf_counter()
    # the lattice engine of the one-cell run with the suspension in the cell's place (same channel, drive, kernel)
    engine = make(cfg, particle=susp)
    wf = engine.waveform
    opts = DriverOptions(samples_per_period=cfg.samples_per_period, snapshot_every=1, check_every=engine.check_every)
    st = run(engine, wf, cfg.periods, opts)
    snaps = np.asarray(st.snap_x)
    cen = susp.centres(snaps)[..., 0]  # (S, 4)
    rel = (cen - cen[0]) / susp.d0
    T = wf.period
    t = np.asarray(st.snap_t)  # from t = 0 (the run records its start), every sample: the period ends are in it
    maxima = []
    for p in range(cfg.periods):
        sel = (t >= p * T) & (t < (p + 1) * T)
        maxima.append(rel[sel].max(axis=0).tolist())
    t_R = [ty.relaxation_time(cfg.eta) for ty in types]
    return {"figure": "figS1", "caption": CAPTION, "t_over_T": (t / T).tolist(), "x_over_d0": rel.tolist(),
            "maxima_over_d0": maxima, "progress_over_d0": _period_progress(t, rel, T, cfg.periods),
            "T1_over_tR": [float(cfg.T1) / tr for tr in t_R], "kS": kS, "soft": [0, 2], "stiff": [1, 3],
            "d0": susp.d0,
            "net_over_d0": (rel[-1]).tolist(), "wall_s": time.perf_counter() - t0}


suspension_point.resolve = _resolve


def points(params: dict) -> list:
    from softprop.core.sweep import Point

    quick = bool(params.get("quick", True))
    values = {k: v for k, v in params.items() if k not in ("quick", "cache_dir")}
    return [Point("softprop.apps.experiments.figS1:suspension_point", {"values": values, "quick": quick},
                  resolved=_resolve(values, quick), label="four RBCs, soft and stiff", group="figS1")]


def assemble(params: dict, results: list) -> dict:
    r = results[0]
    return r if r is not None else {"figure": "figS1", "caption": CAPTION, "maxima_over_d0": None}


def run(params: dict | None = None) -> dict:
    return run_figure(sys.modules[__name__], params)


CLAIM = "soft RBCs (1, 3) progress further per period than stiff ones (2, 4)"


def checks(res: dict) -> list:
    m = res.get("progress_over_d0")
    if not m:
        return [check(CLAIM, "point failed", None)]
    last = np.asarray(m[-1])
    soft, stiff = last[res["soft"]], last[res["stiff"]]
    tr = res.get("T1_over_tR")
    regime = f" (one T1: {tr[0]:.3g} t_R of a soft cell, {tr[1]:.3g} t_R of a stiff one)" if tr else ""
    return [check(CLAIM, "Delta x/d0 in the last period: " + ", ".join(f"RBC {i + 1} {v:+.4g}"
                                                                       for i, v in enumerate(last)) + regime
                  + "; maxima of (x_c - x_0)/d0: " + ", ".join(f"{v:+.4f}" for v in res["maxima_over_d0"][-1]),
                  bool(soft.min() > stiff.max()))]


def plot(res: dict, out_dir) -> list[Path]:
    from softprop.apps.experiments.common import subplots

    fig, ax = subplots(1, 2, figsize=(10, 3.6))
    x = np.asarray(res["x_over_d0"])
    m = np.asarray(res["maxima_over_d0"])
    for i in range(x.shape[1]):
        lab = ("soft" if i in res["soft"] else "stiff") + f" RBC {i + 1}"
        ls = "-" if i in res["soft"] else "--"
        ax[0].plot(res["t_over_T"], x[:, i], ls, lw=0.8, label=lab)
        ax[1].plot(np.arange(1, m.shape[0] + 1), m[:, i], "o" + ls, label=lab)
    ax[0].set_xlabel("t / T")
    ax[0].set_ylabel(r"$(x_c - x_0)/d_0$")
    ax[1].set_xlabel("period")
    ax[1].set_ylabel(r"maximum of $(x_c - x_0)/d_0$")
    legend_outside(ax[1])
    return save(fig, out_dir, "figS1")
