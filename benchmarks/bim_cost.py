"""Cost of one right-hand side of engine=bim (hydro/bim_slit.SlitBimSystem) against the slit engine's
(hydro/slit.SlitSystem) on the same mesh and grid, its parts, and the estimated time of a period (docs/bim.md
"Cost of the engine").

    python -m benchmarks.bim_cost [--subdivisions 3,4,5] [--repeat 3] [--json PATH]
    python -m benchmarks.bim_cost --ewald     # the flat against the ewald local sum (bim_ewald.json)
    python -m benchmarks.bim_cost --docs      # docs/bim.md's tables from the JSONs

The case is preset half's walled RBC (r0 = 4.5, 64 x 24 x 64, dx = 1, chi 0.375, T1 = 87 t_R; the default split
alpha = 4 / (ny/2 - 1.3 r0) = 0.65, local range 6.15 dx) at ``--subdivisions`` (642 / 2562 nodes), at a
smoothly deformed shape (the rest shape plus 0.2 sin of the rotated coordinates / 3) and its membrane forces
(``--subdivisions 5``, 10242 nodes: beyond what a run's configuration accepts, measured for the cost alone).
Per mesh, one thread (NUMBA_NUM_THREADS=1 and one FFT worker are set here), the best of ``--repeat`` after a
warm-up:

* ``bim``: SlitBimSystem.velocity (forces, density, slit single layer, Poiseuille, volume correction), with
  its parts: ``local`` (the singular, near and far faces of the screened Stokeslet, flat sum), ``local_cells``
  (the same by the cell-list sum, the previous method, for the ratio), ``spread``, ``solve``, ``interpolate``,
  ``global`` (the grid part: the three plus the mean mode), ``forces`` (particle.forces, the mechanics) and
  ``volume`` (the correction);
* ``bim`` also splits ``local`` into ``local_far`` (the far rule's vectorised pass over every face, the O(N^2)
  part) and ``local_singular_near`` (the singular and near faces' own rules: the singular part of the issue's
  breakdown);
* ``slit``: SlitSystem.velocity (forces, peskin4 spreading, SlitStokes on the kernel's planes and columns,
  interpolation, Poiseuille), the slit engine's right-hand side on the same grid, with its ``forces`` (the same
  mechanics) and ``disturbance`` (kernel support, spreading, solve, interpolation);
* the time-stepping estimate of a period as the engine would take it (softprop.engines.common: rkc2 at
  min(0.25 t_R, the flow's wall-strain limit), the stage count from the membrane's largest rate at the start
  shape, steps not crossing the waveform's switch): steps, stages, evaluations and the estimated wall time
  (evaluations x the measured bim time; the stability rechecks and any rejected steps not counted).

Writes JSON (default benchmarks/data/bim_cost.json) and prints the ratios.

``--ewald`` measures instead, in one process per mesh, the local part by the flat sum and by
``local_method="ewald"`` (bim_local = ewald: the far-rule pass split at alpha2 = max(2 alpha, 0.55 / the rest
mesh's mean edge) into a short cell-list pass and the gridded band, hydro/ewald_band.py): the right-hand side
with each sum, alternated ``--repeat`` times (medians, the local parts from the operators' own timing, and the
median of the pairs' local ratios), the ewald sum's ``short``, ``band`` and
``singular_near`` parts, its largest deviation from the flat sum (relative to the largest
velocity), the right-hand side and the period estimate with each (JSON benchmarks/data/bim_ewald.json).
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "benchmarks" / "data" / "bim_cost.json"
EWALD_JSON = ROOT / "benchmarks" / "data" / "bim_ewald.json"


def _best(fn, repeat: int) -> float:
    fn()
    best = math.inf
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def systems(sub: int):
    """(config, bim system, slit system, deformed positions (3, N)) of preset half at ``sub`` subdivisions, both
    systems built as their engines build them (softprop.engines.bim / slit), one FFT worker."""
    from softprop.config import resolve_rbc_lbm
    from softprop.hydro.bim_slit import SlitBimSystem, SlitSingleLayer, default_alpha
    from softprop.hydro.slit import SlitStokes, SlitSystem
    from softprop.lbm.ibm import ImmersedBoundary

    cfg = resolve_rbc_lbm({"preset": "half", "engine": "bim", "subdivisions": min(sub, 4)})
    if sub > 4:
        # a run's configuration stops at 2562 nodes (subdivisions <= 4); the 10242-node mesh is measured
        # here on the same systems, built from a copy of the configuration with the finer mesh
        cfg = cfg.model_copy(update={"subdivisions": sub})
    particle = cfg.make_particle()
    wf = cfg.make_waveform()
    op = SlitSingleLayer(particle.faces, half_gap=0.5 * cfg.ny, box=(cfg.Sx, cfg.Sz), dx=1.0,
                         alpha=default_alpha(0.5 * cfg.ny, cfg.r0), mu=cfg.eta)
    bim = SlitBimSystem(particle, op, wf)
    solver = SlitStokes(cfg.Sx, cfg.ny, cfg.Sz, cfg.eta, precision=cfg.precision, workers=1)
    slit = SlitSystem(particle, solver, ImmersedBoundary(cfg.ny, cfg.kernel), wf)
    x = particle.instance(cfg.start_origin(), cfg.start_rotation())
    return cfg, bim, slit, np.ascontiguousarray(x + 0.2 * np.sin(x[[1, 2, 0]] / 3))


def period_estimate(cfg, bim, x0) -> dict:
    """Steps, RKC2 stages and right-hand sides of one period as the engine steps it (module docstring)."""
    from softprop.config import RKC_DT_OVER_TR, SLIT_MAX_WALL_STRAIN
    from softprop.hydro.integrators import RKC2

    rate = bim.max_rate(x0)
    wf = bim.waveform
    dt = min(RKC_DT_OVER_TR * cfg.t_R, SLIT_MAX_WALL_STRAIN * 0.5 * cfg.ny / (2.0 * wf.peak()), float(cfg.T1))
    steps = stages = evals = 0
    for sec in wf.sections():
        n = int(math.ceil((sec.t1 - sec.t0) / dt - 1e-9))
        s = RKC2.for_rate((sec.t1 - sec.t0) / n, rate).stages
        steps += n
        stages = max(stages, s)
        evals += n * s
    return {"rate_tR": rate * cfg.t_R, "dt_over_tR": dt / cfg.t_R, "T1_over_tR": cfg.T1 / cfg.t_R, "steps": steps,
            "stages": stages, "evaluations": evals}


def measure(sub: int, repeat: int = 3) -> dict:
    from softprop.hydro.bim import nodal_areas
    from softprop.hydro.bim_slit import SlitSingleLayer, volume_projection

    cfg, bim, slit, x = systems(sub)
    op = bim.op
    F = bim.particle.forces(x, np.zeros_like(x))
    f = np.ascontiguousarray(F / nodal_areas(x, op.faces))
    amp = cfg.u1
    row = {"subdivisions": sub, "nodes": int(x.shape[1]), "r0": cfg.r0, "grid": [cfg.Sx, cfg.ny, cfg.Sz],
           "alpha": op.alpha, "local_range": op.rc}
    timings = []
    bim.velocity(x, amp)
    for _ in range(repeat):
        t = time.perf_counter()
        bim.velocity(x, amp)
        timings.append((time.perf_counter() - t, dict(op.last_timing)))
    total, parts = min(timings, key=lambda p: p[0])
    cells = SlitSingleLayer(op.faces, op.W, (op.Lx, op.Lz), op.dx, op.alpha, mu=op.mu, local_method="cells")
    v = bim.velocity(x, amp)
    row["bim"] = {"total": total, **{k: parts[k] for k in ("local", "local_far", "local_singular_near", "spread",
                                                           "solve", "interpolate", "global")},
                  "local_cells": _best(lambda: cells.local(x, f), repeat),
                  "forces": _best(lambda: bim.particle.forces(x, np.zeros_like(x)), repeat),
                  "volume": _best(lambda: volume_projection(x, op.faces, v), repeat)}
    row["slit"] = {"total": _best(lambda: slit.velocity(x, amp), repeat),
                   "forces": _best(lambda: slit.particle.forces(x, np.zeros_like(x)), repeat),
                   "disturbance": _best(lambda: slit.disturbance(x, F), repeat)}
    row["ratio_bim_over_slit"] = total / row["slit"]["total"]
    row["ratio_cells_over_flat"] = row["bim"]["local_cells"] / row["bim"]["local"]
    row["period"] = period_estimate(cfg, bim, x0=np.ascontiguousarray(
        bim.particle.instance(cfg.start_origin(), cfg.start_rotation())))
    row["period"]["estimated_s"] = row["period"]["evaluations"] * total
    row["period"]["estimated_s_cells"] = row["period"]["evaluations"] * (total - parts["local"]
                                                                        + row["bim"]["local_cells"])
    return row


def measure_ewald(sub: int, repeat: int = 3) -> dict:
    """The local part by the flat and the ewald sums (module docstring, ``--ewald``) in one process, with the
    right-hand side and the period estimate of each."""
    from softprop.engines.bim import ewald_alpha
    from softprop.hydro.bim import nodal_areas
    from softprop.hydro.bim_slit import SlitSingleLayer

    cfg, bim, _, x = systems(sub)
    op = bim.op
    f = np.ascontiguousarray(bim.particle.forces(x, np.zeros_like(x)) / nodal_areas(x, op.faces))
    a2 = ewald_alpha(op.alpha, bim.particle)
    ew = SlitSingleLayer(op.faces, op.W, (op.Lx, op.Lz), op.dx, op.alpha, mu=op.mu, local_method="ewald",
                         ewald_alpha=a2)
    ref = op.local(x, f)
    dev = float(np.abs(ew.local(x, f) - ref).max() / np.abs(ref).max())

    from softprop.hydro.bim_slit import SlitBimSystem

    bim_e = SlitBimSystem(bim.particle, ew, bim.waveform)
    # the two right-hand sides alternated, so that a change of the machine's load falls on both alike: each time
    # is the median of its runs (the local part's from the operator's own timing), the ratio the median of the
    # pairs' ratios
    bim.velocity(x, cfg.u1)
    bim_e.velocity(x, cfg.u1)
    runs = []
    for _ in range(repeat):
        t = time.perf_counter()
        bim.velocity(x, cfg.u1)
        t1 = time.perf_counter()
        lf = op.last_timing["local"]
        bim_e.velocity(x, cfg.u1)
        t2 = time.perf_counter()
        runs.append({"total_flat": t1 - t, "total_ewald": t2 - t1, "flat": lf, "local": ew.last_timing["local"],
                     "ratio": lf / ew.last_timing["local"],
                     **{k: ew.last_timing[k] for k in ("local_short", "local_band", "local_singular_near")}})
    med = {k: float(np.median([r[k] for r in runs])) for k in runs[0]}
    total, total_e, flat, local, ratio = (med[k] for k in ("total_flat", "total_ewald", "flat", "local", "ratio"))
    parts = med
    period = period_estimate(cfg, bim, x0=np.ascontiguousarray(
        bim.particle.instance(cfg.start_origin(), cfg.start_rotation())))
    return {"subdivisions": sub, "nodes": int(x.shape[1]), "alpha": op.alpha, "alpha2": a2, "bim_total": total,
            "bim_total_ewald": total_e, "local_flat": flat, "local": local, "short": parts["local_short"],
            "band": parts["local_band"], "singular_near": parts["local_singular_near"],
            "band_grid": list(ew.band.last_grid), "deviation_from_flat": dev, "ratio_flat_over_ewald": ratio,
            "pairs": repeat, "evaluations": period["evaluations"], "period_s_flat": period["evaluations"] * total,
            "period_s_ewald": period["evaluations"] * total_e}


def _duration(seconds: float) -> str:
    return f"{seconds / 60:.0f} min" if seconds < 7200 else f"{seconds / 3600:.1f} h"


def ewald_table(data: dict) -> str:
    """docs/bim.md's table of the ewald local sum (markdown) from its JSON (``--ewald``)."""
    lines = ["| nodes | alpha2 | local (flat) | local (ewald) | of it: short; band; singular + near | band grid | "
             "flat / ewald | deviation from flat | bim (flat) | bim (ewald) | period (flat) | period (ewald) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in data["rows"]:
        lines.append(f"| {r['nodes']} | {r['alpha2']:.3f} | {r['local_flat']:.4f} | {r['local']:.4f} | "
                     f"{r['short']:.4f}; {r['band']:.4f}; {r['singular_near']:.4f} | "
                     f"{' x '.join(str(n) for n in r['band_grid'])} | {r['ratio_flat_over_ewald']:.2f} | "
                     f"{r['deviation_from_flat']:.1e} | {r['bim_total']:.4f} | "
                     f"{r['bim_total_ewald']:.4f} | {_duration(r['period_s_flat'])} | "
                     f"{_duration(r['period_s_ewald'])} |")
    return "\n".join(lines)


def table(data: dict) -> str:
    """docs/bim.md's cost table (markdown) from the JSON."""
    lines = ["| nodes | bim | local (flat) | of it: far rule; singular + near | local (cells) | cells / flat | grid | "
             "forces | volume | slit | of it: forces; disturbance | bim / slit | stages | "
             "right-hand sides per period | period (estimate) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in data["rows"]:
        b, p, sl = r["bim"], r["period"], r["slit"]
        split = (f"{b['local_far']:.4f}; {b['local_singular_near']:.4f}" if "local_far" in b else "")
        slit_split = (f"{sl['forces']:.1e}; {sl['disturbance']:.4f}" if "disturbance" in sl else "")
        lines.append(f"| {r['nodes']} | {b['total']:.4f} | {b['local']:.4f} | {split} | {b['local_cells']:.4f} | "
                     f"{r['ratio_cells_over_flat']:.2f} | {b['global']:.4f} | {b['forces']:.1e} | {b['volume']:.1e} | "
                     f"{sl['total']:.4f} | {slit_split} | {r['ratio_bim_over_slit']:.0f} | {p['stages']} | "
                     f"{p['evaluations']} | "
                     f"{_duration(p['estimated_s'])} (cells {_duration(p['estimated_s_cells'])}) |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subdivisions", default="3,4,5")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=str(JSON))
    ap.add_argument("--docs", action="store_true", help="write docs/bim.md's cost tables from the JSON and stop")
    ap.add_argument("--ewald", action="store_true", help="measure the flat against the ewald local sum alone "
                    f"(JSON {EWALD_JSON.relative_to(ROOT)})")
    a = ap.parse_args(argv)
    if a.docs:
        from benchmarks.common import write_marked_block

        write_marked_block(ROOT / "docs" / "bim.md", "bim-cost", table(json.loads(Path(a.json).read_text())))
        write_marked_block(ROOT / "docs" / "bim.md", "bim-ewald", ewald_table(json.loads(EWALD_JSON.read_text())))
        return None
    if a.ewald:
        rows = []
        for sub in (int(s) for s in a.subdivisions.split(",")):
            r = measure_ewald(sub, a.repeat)
            rows.append(r)
            print(f"{r['nodes']} nodes: local flat {r['local_flat']:.4f} s, ewald {r['local']:.4f} s (alpha2 "
                  f"{r['alpha2']:.3f}; short {r['short']:.4f}, band {r['band']:.4f} on {r['band_grid']}): flat/ewald "
                  f"x{r['ratio_flat_over_ewald']:.2f}, deviation {r['deviation_from_flat']:.1e}", flush=True)
        data = {"date": datetime.date.today().isoformat(), "threads": os.environ.get("NUMBA_NUM_THREADS"),
                "load_average": os.getloadavg()[0], "rows": rows}
        EWALD_JSON.write_text(json.dumps(data, indent=1))
        return data
    rows = []
    for sub in (int(s) for s in a.subdivisions.split(",")):
        r = measure(sub, a.repeat)
        rows.append(r)
        b, p = r["bim"], r["period"]
        print(f"{r['nodes']} nodes: bim {b['total']:.4f} s (local {b['local']:.4f}, cells {b['local_cells']:.4f}: "
              f"x{r['ratio_cells_over_flat']:.2f}; grid {b['global']:.4f}; forces {b['forces']:.2e}; volume "
              f"{b['volume']:.2e}), slit {r['slit']['total']:.4f} s: bim/slit {r['ratio_bim_over_slit']:.1f}; "
              f"period: {p['steps']} steps x {p['stages']} stages = {p['evaluations']} rhs, ~{p['estimated_s']:.0f} s "
              f"(cells {p['estimated_s_cells']:.0f} s)", flush=True)
    data = {"date": datetime.date.today().isoformat(), "threads": os.environ.get("NUMBA_NUM_THREADS"),
            "load_average": os.getloadavg()[0], "rows": rows}
    path = Path(a.json)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=1))
    return data


if __name__ == "__main__":
    # one thread, set before numba starts its pool (a module-level setting would change the environment of
    # whatever imports this module, e.g. the test that checks the docs tables)
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    main()
