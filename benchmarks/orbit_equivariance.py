"""The translation floor of a walled engine's period map: how far P commutes with a sub-grid shift of the cell
(docs/orbit.md "The translation floor"; issue 40's slit check).

    python -m benchmarks.orbit_equivariance [--case NAME ...] [--shifts 0.125,0.25,0.5] [--json PATH]
    python -m benchmarks.orbit_equivariance --docs     # docs/orbit.md's table from the JSON

A relative periodic orbit P(X) = X + dx e_x exists only for a map that commutes with translations along x:
P(X + s e_x) = P(X) + s e_x. The boundary integral's map does to the aliasing of its resolved Gaussian; the
immersed boundary's does not (the kernel's weights depend on the node's sub-grid position, docs/slit.md "The
numerical floor"). Per case, from the committed state of a long run (the orbit search's start), one period from
X and from X shifted by s lattice spacings along x and along z: the floor is

    E(s) = max_nodes |S(P(X + s e)) - S(P(X))| / d0,

S centring the result on X's centroid in x and z (the orbit's residual norm, apps/orbit.py). E is the distance
between the orbits at two sub-grid phases: it bounds how periodic a plain run can be that meets a new phase each
period (the shift it makes, its step modulo the grid), not the search's fixed point at one phase. Each period map is stored under the case's folder (``maps/``; the orbit search's
store, so maps it already made are replayed).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "benchmarks" / "data" / "orbit_equivariance.json"
STUDIES = ROOT / "studies"
#: case -> (the orbit search whose parameters and start state it uses, what it is)
CASES = {
    "slit_r45_C03_from48": "slit, preset half, C1 = 0.03, 642 nodes, heun (the slit orbit search's start: "
                           "slit_r45_C03_48 at period 48)",
    "bim_r45_C03_m162_from12": "bim, preset half, C1 = 0.03, 162 nodes, rkc2 (the bim orbit's start: "
                               "bim_r45_C03_m162 at period 12)",
}
SHIFTS = (0.125, 0.25, 0.5)


def period_map_of(case: str, log=print):
    """(the period map, the start state (3, N), its run's periods, the orbit.json) of the orbit search ``case``
    (studies/orbits/CASE), its maps stored and replayed in the search's ``maps/``."""
    from softprop.apps.orbit import build, start_state

    folder = STUDIES / "orbits" / case
    o = json.loads((folder / "orbit.json").read_text())
    pm = build(o["model"], {k: v for k, v in o["params"].items() if v is not None})
    pm.cache_dir = folder / "maps"
    pm.cache_dir.mkdir(exist_ok=True)
    pm.log = log
    x, run_periods = start_state(pm, str(ROOT / o["start_from"]))
    return pm, x, run_periods, o


def settle(case: str, shift: float, periods: int, axis: str = "z", log=print) -> dict:
    """The plain run continued ``periods`` periods from the case's start state shifted by ``shift`` spacings along
    ``axis`` (each period a stored map): does the step return to the unshifted run's (a transient of the shape
    at the new sub-grid position) or settle elsewhere (a floor of the settled step)?"""
    pm, x, _, _ = period_map_of(case, log)
    x = x.copy()
    x["xyz".index(axis)] += shift
    steps = []
    for k in range(periods):
        y = pm(x, f"settle {axis} {shift:g}: period {k + 1}")
        steps.append((float(y[0].mean()) - float(x[0].mean())) / pm.d0)
        log(f"{case}: shifted {axis} {shift:g} dx, period {k + 1}: step {steps[-1]:+.6f} d0")
        x = y
    return {"axis": axis, "shift_dx": shift, "steps_over_d0": steps}


def measure(case: str, shifts=SHIFTS, log=print) -> dict:
    """E(s) along x and z for the orbit search ``case`` (studies/orbits/CASE: its orbit.json's parameters and
    start state)."""
    from softprop.apps.orbit import Shooting

    pm, x, run_periods, o = period_map_of(case, log)
    c0 = x.mean(axis=1)
    d0 = pm.d0
    centred = Shooting(pm, x, 1e-6, None).shift  # the search's own centring (x and z on X's centroid)

    y0 = pm(x, "unshifted")
    ref = centred(y0)
    step0 = (float(y0[0].mean()) - c0[0]) / d0
    res0 = float(np.linalg.norm(ref - x, axis=0).max()) / d0
    rows = []
    for axis, name in ((0, "x"), (2, "z")):
        for s in shifts:
            xs = x.copy()
            xs[axis] += s
            ys = pm(xs, f"shift {name} {s:g}")
            e = float(np.linalg.norm(centred(ys) - ref, axis=0).max()) / d0
            step = (float(ys[0].mean()) - xs[0].mean()) / d0
            rows.append({"axis": name, "shift_dx": s, "floor_over_d0": e, "step_over_d0": step,
                         "step_change_over_d0": step - step0})
            log(f"{case}: shift {name} {s:g} dx: E = {e:.3e} d0, step {step:+.6f} ({step - step0:+.2e}) d0")
    return {"case": case, "what": CASES.get(case, ""), "engine": o["engine"], "nodes": int(x.shape[1]),
            "start_run_periods": run_periods, "step_over_d0": step0, "residual_over_d0": res0,
            "step_mod_dx": float((step0 * d0) % 1.0), "search": {
                "converged": o.get("converged"), "residual_over_d0": o.get("residual_over_d0"),
                "period_maps": o.get("period_maps")}, "shifts": rows}


def table(data: dict) -> str:
    """docs/orbit.md's table (markdown) from the JSON."""
    lines = ["| case | engine | nodes | start: residual (d0) | step (d0; mod dx) | E(s) along x, s = "
             + " / ".join(f"{s:g}" for s in SHIFTS) + " dx | along z | step change, z shifted "
             + " / ".join(f"{s:g}" for s in SHIFTS) + " dx | the search: residual (d0), maps |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in data["rows"]:
        ex = " / ".join(f"{q['floor_over_d0']:.1e}" for q in r["shifts"] if q["axis"] == "x")
        ez = " / ".join(f"{q['floor_over_d0']:.1e}" for q in r["shifts"] if q["axis"] == "z")
        dz = " / ".join(f"{q['step_change_over_d0']:+.1e}" for q in r["shifts"] if q["axis"] == "z")
        s = r["search"]
        lines.append(f"| `{r['case']}` | {r['engine']} | {r['nodes']} | {r['residual_over_d0']:.1e} | "
                     f"{r['step_over_d0']:+.5f}; {r['step_mod_dx']:.3f} dx | {ex} | {ez} | {dz} | "
                     f"{s['residual_over_d0']:.1e} ({'converged' if s['converged'] else 'not converged'}), "
                     f"{s['period_maps']} |")
    return "\n".join(lines)


def settle_table(data: dict) -> str:
    """docs/orbit.md's table of the plain runs continued from a shifted start state (markdown) from the JSON."""
    lines = ["| case | shift | unshifted step (d0) | step per period after the shift (d0) |", "| --- | --- | --- | --- |"]
    for r in data["rows"]:
        st = r.get("settle")
        if st:
            lines.append(f"| `{r['case']}` | {st['shift_dx']:g} dx along {st['axis']} | {r['step_over_d0']:+.5f} | "
                         + ", ".join(f"{v:+.5f}" for v in st["steps_over_d0"]) + " |")
    if len(lines) == 2:
        lines.append("| (no shifted run yet) | | | |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", action="append", choices=sorted(CASES), help="default: every case")
    ap.add_argument("--shifts", default=",".join(f"{s:g}" for s in SHIFTS))
    ap.add_argument("--json", default=str(JSON))
    ap.add_argument("--settle", type=int, default=0, metavar="N",
                    help="also continue the plain run N periods from the start state shifted by the largest shift "
                         "along z (merged into the case's row)")
    ap.add_argument("--docs", action="store_true", help="write docs/orbit.md's table from the JSON and stop")
    a = ap.parse_args(argv)
    if a.docs:
        from benchmarks.common import write_blocks_from_json

        write_blocks_from_json(ROOT / "docs" / "orbit.md", a.json,
                               {"orbit-equivariance": table, "orbit-equivariance-settle": settle_table})
        return None
    shifts = tuple(float(s) for s in a.shifts.split(","))
    path = Path(a.json)
    old = {r["case"]: r for r in json.loads(path.read_text())["rows"]} if path.exists() else {}
    for case in a.case or sorted(CASES):
        log = lambda m: print(m, flush=True)  # noqa: E731
        row = measure(case, shifts, log=log)
        if a.settle:
            row["settle"] = settle(case, max(shifts), a.settle, log=log)
        elif "settle" in old.get(case, {}):
            row["settle"] = old[case]["settle"]
        old[case] = row
        data = {"date": datetime.date.today().isoformat(), "rows": [old[c] for c in sorted(old)]}
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=1))
    print(table(data))
    return data


if __name__ == "__main__":
    # one thread as a script (the figures of the docs); a caller's process (a test) keeps its own numba setting
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    main()
