"""The cost of the periodic state by shooting against waiting for it (issue 40, item 4; docs/orbit.md "Cost").

    python -m benchmarks.orbit_cost [--cases NAME,...] [--solvers NAME,...] [--store DIR] [--json PATH]
    python -m benchmarks.orbit_cost --table [--json PATH]         # the markdown table of the JSON
    python -m benchmarks.orbit_cost --update-docs [--json PATH]   # rewrite that table in docs/orbit.md
    python -m benchmarks.orbit_cost --noise CASE [--store DIR]    # the map's noise floor, products vs step

Per case: the **plain run** as the chain of its period maps from the start shape (the run core's periods, the
clock restarted at t = 0 each period), with the plain residual |P(X_k) - X_k - dx e_x - dz e_z| / d0 (largest
node) of every period k, and the first period at which it is at most the case's tolerance (``None``: not within
``plain_periods``); and **the orbit search** of each solver (``newton``: the halving line search; ``hookstep``: the
trust region on the GMRES Krylov space; ``scipy``: ``newton_krylov``; ``newton_picard``: Newton on the dominant
multipliers' subspace, Picard on the rest) from the case's start periods to the same
tolerance, multipliers off: its period maps (start + search) and Newton steps, converged or not within the case's
``max_maps``. Counts, not timings (the machine is shared); one period map is one plain period's work.

With ``--store DIR`` every period map is kept under ``DIR/<case>/`` (the orbit's own store): a rerun replays them,
so the slit cases can be finished over several sessions. Writes the JSON (default
benchmarks/data/orbit_cost.json; cases not run keep their previous entries).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "benchmarks" / "data" / "orbit_cost.json"
DOCS = ROOT / "docs" / "orbit.md"
MARK = "orbit-cost"

SOLVERS = ("newton", "hookstep", "scipy", "newton_picard")
#: the slit's cheapest case of the C1 = 0.03 stall (preset half's groups at r0 = 3, 162 nodes: 43 x 16 x 43)
SLIT_R3 = {"engine": "slit", "preset": "half", "C1": 0.03, "r0": 3.0, "subdivisions": 2}
#: cheaper still: preset half's groups at r0 = 2.25 on the 42-node mesh (32 x 12 x 32; ~1.5 s a map)
SLIT_R225 = {"engine": "slit", "preset": "half", "C1": 0.03, "r0": 2.25, "subdivisions": 1}


def _capsule_r0() -> float:
    """The 42-node capsule's radius of edge 1 (tests/unit/test_orbit.py's; the default keeps the paper's 6.63)."""
    from softprop.models.particles.capsule import edge_for_radius

    return 1.0 / edge_for_radius(1.0, 1)


CAPSULE_R0 = _capsule_r0()
#: name: (model, run keys, orbit keys, plain periods, solvers, what)
CASES = {
    "minimal": ("minimal", {}, {"start_periods": 1, "orbit_tol": 1e-9}, 6, SOLVERS, "minimal (default)"),
    "minimal_T2": ("minimal", {"T1": 0.0628}, {"start_periods": 1, "orbit_tol": 1e-9}, 60, SOLVERS,
                   "minimal, T1 = 0.0628"),
    "ring_T2": ("ring", {"T1": 0.377, "integrator": "rk4", "dt": 1e-3}, {"start_periods": 1, "orbit_tol": 1e-9}, 20,
                SOLVERS, "ring, T1 = 0.377 (rk4, dt 1e-3)"),
    "capsule_T2": ("capsule", {"subdivisions": 1, "r0": CAPSULE_R0, "T1": 17.2}, {"start_periods": 1,
                   "orbit_tol": 1e-9}, 20, SOLVERS, "capsule, 42 nodes (r0 of edge 1), T1 = 17.2"),
    "slit_r3": ("rbc", SLIT_R3, {"start_periods": 2, "orbit_tol": 1e-5, "krylov_dim": 20, "max_maps": 40}, 40,
                ("newton", "hookstep"), "rbc slit, C1 = 0.03, r0 = 3, 162 nodes"),
    "slit_r225": ("rbc", SLIT_R225, {"start_periods": 2, "orbit_tol": 1e-8, "max_maps": 200}, 60,
                  ("hookstep", "newton_picard"), "rbc slit, C1 = 0.03, r0 = 2.25, 42 nodes"),
    # issue 40's check (642 nodes, 13-20 s a map here): not in the default --cases; its search is docs/orbit.md's
    "slit_half": ("rbc", {"engine": "slit", "preset": "half", "C1": 0.03},
                  {"start_periods": 8, "orbit_tol": 1e-5, "krylov_dim": 30, "max_maps": 400}, 48,
                  ("hookstep", "newton_picard"), "rbc slit, preset half, C1 = 0.03, 642 nodes"),
}
#: the cases a plain ``python -m benchmarks.orbit_cost`` runs (slit_half takes hours)
DEFAULT_CASES = tuple(n for n in CASES if n != "slit_half")


def plain_chain(model: str, keys: dict, periods: int, tol: float, store: Path | None) -> dict:
    """The plain run's steps and residuals per period (period maps chained from the start shape)."""
    from softprop.apps.orbit import build

    pm = build(model, keys)
    if store is not None:
        from softprop.io.atomic import safe_mkdir

        store.mkdir(parents=True, exist_ok=True)
        pm.cache_dir = safe_mkdir(store / "maps")
    x = pm.engine.initial_positions()
    d0 = pm.d0
    steps, res = [], []
    for _ in range(periods):
        y = pm(x)
        c = y.mean(axis=1) - x.mean(axis=1)
        r = y - x
        r[0] -= c[0]
        r[2] -= c[2]
        steps.append(float(c[0] / d0))
        res.append(float(np.linalg.norm(r, axis=0).max() / d0))
        x = y
    settled = next((k + 1 for k, v in enumerate(res) if v <= tol), None)
    return {"dx_over_d0": steps, "residual_over_d0": res, "settled_period": settled, "periods": periods}


def run_case(name: str, store: Path | None, solvers=None, previous: dict | None = None) -> dict:
    """One case: its plain chain and the orbit of each of ``solvers`` (default: the case's). With ``previous``
    (the case's entry of the JSON, same keys) its plain chain and the other solvers' orbits are kept."""
    from softprop.apps.orbit import find_orbit

    model, keys, okeys, periods, case_solvers, what = CASES[name]
    solvers = case_solvers if solvers is None else [s for s in solvers if s in case_solvers]
    t0 = time.perf_counter()
    tol = okeys["orbit_tol"]
    keep = previous is not None and previous.get("keys") == keys and previous.get("orbit_keys") == okeys
    out = {"name": name, "what": what, "model": model, "keys": keys, "orbit_keys": okeys,
           "plain": previous["plain"] if keep else plain_chain(model, keys, periods, tol,
                                                                None if store is None else store / name / "plain")}
    out["orbits"] = dict(previous["orbits"]) if keep else {}
    if keep and "T1_over_tR" in previous:
        out["T1_over_tR"] = previous["T1_over_tR"]
    for s in solvers:
        o = find_orbit(model, {**keys, **okeys, "solver": s, "multipliers": 0},
                       out=None if store is None else store / name / s)
        out["orbits"][s] = {k: o[k] for k in ("converged", "dx_over_d0", "residual_over_d0", "residual_history",
                                              "newton_steps", "period_maps", "start_periods")}
        out["T1_over_tR"] = o["T1_over_tR"]
    out["wall_s"] = time.perf_counter() - t0
    return out


#: the difference steps (d0, largest component) of :func:`map_noise`
NOISE_STEPS = (1e-12, 1e-10, 1e-8, 1e-6, 1e-5, 1e-4, 1e-3)


def map_noise(model: str, keys: dict, start_periods: int, store: Path | None = None) -> dict:
    """The period map's noise floor and the products' accuracy against the difference step (issue 40, item 1).

    At X, the state after ``start_periods`` plain periods: P(X) twice (``repeat_identical``: the map is
    deterministic), the slit engine's stability margin there (the membrane's largest rate x dt / the scheme's
    stability radius: the section recheck changes the step above 0.9, a threshold that would make P jump), and the
    product M v along a fixed random direction v of the symmetric class (|v|_inf = 1) at each difference step e of
    :data:`NOISE_STEPS` (d0): ``rel_diff`` is |M_e v - M_1e-6 v| / |M_1e-6 v|. It grows as noise / e below the
    optimum (the map's round-off over e) and as e above it (the map's curvature); ``noise_d0`` is the round-off
    floor of P that the smallest step implies, rel_diff x |M v| x e / sqrt(3N) (RMS per coordinate, d0).
    """
    from softprop.apps.orbit import Shooting, build, mirror_symmetries

    pm = build(model, keys)
    if store is not None:
        from softprop.io.atomic import safe_mkdir

        store.mkdir(parents=True, exist_ok=True)
        pm.cache_dir = safe_mkdir(store / "maps")
    x = pm.engine.initial_positions()
    for _ in range(start_periods):
        x = pm(x)
    y = pm(x)
    cache, pm.cache_dir = pm.cache_dir, None
    t0 = time.perf_counter()
    identical = bool(np.array_equal(pm(x), y))
    wall = time.perf_counter() - t0
    pm.cache_dir = cache
    eng = pm.engine
    rate = getattr(eng.system, "max_rate", None)
    margin = None
    if rate is not None and getattr(eng.scheme, "stability", None):
        margin = float(rate(x, iterations=20) * eng.dt / eng.scheme.stability)
    sh = Shooting(pm, x, 1e-6, None)
    sh.mirrors = mirror_symmetries(x, y, pm.d0)
    v = sh.symmetrise(np.random.default_rng(1).standard_normal(x.size))
    v /= np.abs(v).max()
    prods = {}
    for e in NOISE_STEPS:
        d = pm(x + e * pm.d0 * v.reshape(x.shape)) - y
        d[0] -= d[0].mean()
        d[2] -= d[2].mean()
        prods[e] = d.ravel() / (e * pm.d0)
    ref = prods[1e-6]
    rel = {f"{e:.0e}": float(np.linalg.norm(p - ref) / np.linalg.norm(ref)) for e, p in prods.items()}
    e0 = NOISE_STEPS[0]
    noise = rel[f"{e0:.0e}"] * float(np.linalg.norm(ref)) * e0 / np.sqrt(x.size)
    r = sh.shift(y) - x
    return {"model": model, "keys": keys, "start_periods": start_periods, "nodes": x.shape[1],
            "residual_over_d0": float(np.linalg.norm(r, axis=0).max() / pm.d0), "map_wall_s": wall,
            "repeat_identical": identical, "stability_margin": margin, "mv_norm": float(np.linalg.norm(ref)),
            "rel_diff": rel, "noise_d0": noise}


def table(data: dict) -> str:
    """The markdown table of docs/orbit.md, "Cost", from the JSON ``data``."""
    rows = ["| case | T1/t_R | tolerance (d0) | plain periods to it | " + " | ".join(f"{s}: start + maps (steps)" for s in SOLVERS)
            + " | orbit dx/d0 |", "| --- | --- | --- | --- | " + " | ".join("---" for _ in SOLVERS) + " | --- |"]
    for name in CASES:
        c = data["cases"].get(name)
        if c is None:
            continue
        p = c["plain"]
        plain = str(p["settled_period"]) if p["settled_period"] is not None else \
            f"> {p['periods']} (at {p['periods']}: {p['residual_over_d0'][-1]:.1e})"
        cells = []
        for s in SOLVERS:
            o = c["orbits"].get(s)
            if o is None:
                cells.append("-")
                continue
            cell = f"{o['start_periods']} + {o['period_maps']} ({o['newton_steps'] if o['newton_steps'] is not None else '-'})"
            if not o["converged"]:
                cell += f", not converged ({o['residual_over_d0']:.1e})"
            cells.append(cell)
        best = next((o for o in (c["orbits"].get(s) for s in ("hookstep", "newton", "scipy", "newton_picard"))
                     if o and o["converged"]),
                    None)
        dx = f"{best['dx_over_d0']:+.8g}" if best else "-"
        t1 = f"{c['T1_over_tR']:.3g}" if c.get("T1_over_tR") is not None else "-"
        rows.append(f"| {c['what']} | {t1} | {c['orbit_keys']['orbit_tol']:g} | {plain} | " + " | ".join(cells) + f" | {dx} |")
    return "\n".join(rows) + f"\n\nGenerated by `python -m benchmarks.orbit_cost --update-docs` from " \
                             f"`{data.get('json', 'benchmarks/data/orbit_cost.json')}` ({data.get('machine', '')})."


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(DEFAULT_CASES))
    ap.add_argument("--solvers", default=None, help="only these solvers (comma-separated) of each case; the case's "
                                                    "plain chain and other solvers' entries in the JSON are kept")
    ap.add_argument("--store", default=None, help="keep the period maps under DIR/<case>/ (a rerun replays them)")
    ap.add_argument("--json", default=str(JSON))
    ap.add_argument("--table", action="store_true", help="print the table of the JSON and exit")
    ap.add_argument("--noise", default=None, metavar="CASE",
                    help="the period map's noise floor and the products' accuracy against the difference step at "
                         "CASE's start state (map_noise), into the JSON's noise entry; and exit")
    ap.add_argument("--update-docs", action="store_true", help="rewrite the table in docs/orbit.md and exit")
    a = ap.parse_args(argv)
    path = Path(a.json)
    data = json.loads(path.read_text()) if path.exists() else {"cases": {}}
    if a.noise is not None:
        if a.noise not in CASES:
            ap.error(f"unknown case {a.noise!r}; known: {', '.join(CASES)}")
        model, keys, okeys, *_ = CASES[a.noise]
        r = map_noise(model, keys, okeys["start_periods"], Path(a.store) / a.noise / "plain" if a.store else None)
        data.setdefault("noise", {})[a.noise] = r
        path.write_text(json.dumps(data, indent=1))
        print(json.dumps(r, indent=1))
        return data
    if a.table or a.update_docs:
        if a.update_docs:
            from benchmarks.common import write_marked_block

            write_marked_block(DOCS, MARK, table(data))
        else:
            print(table(data))
        return data
    names = [n for n in a.cases.split(",") if n]
    unknown = set(names) - set(CASES)
    if unknown:
        ap.error(f"unknown cases {sorted(unknown)}; known: {', '.join(CASES)}")
    for n in names:
        solvers = None if a.solvers is None else [s for s in a.solvers.split(",") if s]
        r = run_case(n, Path(a.store) if a.store else None, solvers,
                     data["cases"].get(n) if solvers is not None else None)
        data["cases"][n] = r  # after every case: a long benchmark keeps what it has measured
        data["json"] = str(path.relative_to(ROOT)) if path.is_absolute() and ROOT in path.parents else str(path)
        data["machine"] = (f"{platform.node()}, {os.cpu_count()} cores shared with other jobs, "
                           f"{time.strftime('%Y-%m-%d', time.gmtime())}")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=1))
        print(n, {s: (o["converged"], o["period_maps"]) for s, o in r["orbits"].items()},
              "plain settled", r["plain"]["settled_period"], f"{r['wall_s']:.0f} s", flush=True)
    return data


if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")  # one thread, before numba starts its pool
    main()
