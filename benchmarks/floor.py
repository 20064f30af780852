"""The numerical floor of the walled numbers (issue 38, item 1): what the engines give where the physics gives zero.

    python -m benchmarks.floor [--cases NAME,...] [--periods 2] [--jobs 2] [--json PATH]
    python -m benchmarks.floor --table [--json PATH]          # the markdown table of the JSON (docs/slit.md)
    python -m benchmarks.floor --update-docs [--json PATH]     # rewrite that table in docs/slit.md

Cases (preset ``half``: r0 = 4.5, 642 nodes, 64 x 24 x 64, unless named otherwise):

* ``frozen_slit``, ``frozen_lbm``: a frozen-shape cell (``frozen = true``: the node velocities' rigid-body
  projection, the start shape placed nearest after every step) at A = 4, C1 = 0.12, T1 = 10 t_R (the symmetry
  floor does not need the paper's T1), on the slit engine (``frozen_slit_halfdt``: at half its time step;
  ``frozen_slit_T87``: at the paper's T1 = 87 t_R, the half preset's own) and on the lattice (TRT tau 2,
  ``start = periodic``: no start-up transient of a fluid at rest). |dx| per period is the kinematic-reversibility
  floor: zero for a rigid shape in Stokes flow under a waveform of zero mean, whatever the grid (the motion is a
  function of the integrated flow only), except for the frozen membrane forces' own rigid drift (next case), the
  time step and, on the lattice, the fluid's memory.
* ``frozen_slit_quiescent`` (``_x025``: started 0.25 dx off the node along x): the same frozen cell with u~ = 0
  for one period of that waveform: the drift of the membrane's own forces alone (the rigid part of the flow they
  make: zero by symmetry in the continuum and at the grid's symmetric positions x0 = 0, 0.5; the kernel's
  sub-grid position breaks it elsewhere).
* ``inv_base``, ``inv_roll90``, ``inv_shift``: the same run (slit engine, C1 = 0.03 at the paper's T1 = 87 t_R)
  with the mesh turned 90 deg about the cell's axis x (``roll = 90``: the same shape, another mesh orientation
  against the walls) and with the cell started 0.5 dx off the grid along x and z (``x0 = z0 = 0.5``; and each
  alone, ``inv_shift_x``, ``inv_shift_z``): the spread
  of the step is the discretisation floor at this grid. Their summaries' ``lattice.shape`` give the volume and
  area at every section end and their drift per period (item 1d).
* ``relax``: quiescent relaxation (u~ = 0) on the slit engine at r0 = 3 (the half preset's groups, 642 nodes,
  43 x 16 x 43) of the cell with its cross-section squeezed (y stretched by 1.1, z by 1/1.1: the shape of the slow
  cross-sectional mode) for ``--relax-tR`` t_R (rkc2 at 1 t_R): the energy must fall monotonically and the centre
  stop; its drift over the last quarter is the floor of spontaneous propulsion (d0 per t_R). ``relax_reference``:
  the same from the unsqueezed start shape (the biconcave reference is not this membrane's energy minimum);
  ``relax_x025``, ``relax_reference_x025``: both started 0.25 dx off the node along x.

Writes the JSON (default benchmarks/data/floor.json; cases not run keep their previous entries).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "benchmarks" / "data" / "floor.json"
DOCS = ROOT / "docs" / "slit.md"
BEGIN, END = "<!-- floor-table: begin (python -m benchmarks.floor --update-docs) -->", "<!-- floor-table: end -->"

FROZEN = {"preset": "half", "A": 4.0, "T1_over_tR": 10.0, "frozen": True}
INVARIANCE = {"engine": "slit", "preset": "half", "C1": 0.03}
FROZEN_BIM = {**FROZEN, "engine": "bim", "integrator": "rkc2", "subdivisions": 2}
INVARIANCE_BIM = {"engine": "bim", "preset": "half", "C1": 0.03, "integrator": "rkc2", "subdivisions": 2}
CASES = {
    "frozen_slit": ("run", {**FROZEN, "engine": "slit"}),
    "frozen_slit_halfdt": ("run", {**FROZEN, "engine": "slit", "integrator": "heun", "dt_over_tR": 0.0587}),
    "frozen_slit_T87": ("run", {**FROZEN, "engine": "slit", "T1_over_tR": 86.91577208130794}),
    "frozen_lbm": ("run", {**FROZEN, "start": "periodic"}),
    "frozen_slit_quiescent": ("quiescent", {**FROZEN, "engine": "slit"}),
    "frozen_slit_quiescent_x025": ("quiescent", {**FROZEN, "engine": "slit", "x0": 0.25}),
    "inv_base": ("run", INVARIANCE),
    "inv_roll90": ("run", {**INVARIANCE, "roll": 90.0}),
    "inv_shift": ("run", {**INVARIANCE, "x0": 0.5, "z0": 0.5}),
    "inv_shift_x": ("run", {**INVARIANCE, "x0": 0.5}),
    "inv_shift_z": ("run", {**INVARIANCE, "z0": 0.5}),
    # the boundary integral's floor (engine=bim; issue 41, "the numerical floor of every walled number"): the
    # bim_r45_C*_m162 rows' protocol (162 nodes, rkc2 at 0.25 t_R), the frozen cell and its quiescent drift, and
    # the invariance of the step under the mesh's roll and the cell's sub-grid placement
    "frozen_bim": ("run", FROZEN_BIM),
    "frozen_bim_quiescent": ("quiescent", FROZEN_BIM),
    "frozen_bim_quiescent_x025": ("quiescent", {**FROZEN_BIM, "x0": 0.25}),
    "inv_bim_base": ("run", INVARIANCE_BIM),
    "inv_bim_roll90": ("run", {**INVARIANCE_BIM, "roll": 90.0}),
    "inv_bim_shift": ("run", {**INVARIANCE_BIM, "x0": 0.5, "z0": 0.5}),
    "inv_bim_shift_x": ("run", {**INVARIANCE_BIM, "x0": 0.5}),
    "inv_bim_shift_z": ("run", {**INVARIANCE_BIM, "z0": 0.5}),
    # the mesh-roll spread at the next mesh (642 nodes): a discretisation floor falls with the mesh, a physical
    # dependence on the cell's orientation would not
    "inv_bim_base_m642": ("run", {**INVARIANCE_BIM, "subdivisions": 3}),
    "inv_bim_roll90_m642": ("run", {**INVARIANCE_BIM, "subdivisions": 3, "roll": 90.0}),
    # the mesh roll at the smallest bim step (C1 = 0.015, +3.4e-4 d0 at 162 nodes): is the floor a fraction of the
    # step (as the walled tables assume when they carry the C1 = 0.03 floor to the other rows) or an absolute size?
    "inv_bim_base_C015": ("run", {**INVARIANCE_BIM, "C1": 0.015}),
    "inv_bim_roll90_C015": ("run", {**INVARIANCE_BIM, "C1": 0.015, "roll": 90.0}),
    "relax": ("relax", {"engine": "slit", "preset": "half", "r0": 3.0, "integrator": "rkc2", "dt_over_tR": 1.0}),
    "relax_reference": ("relax", {"engine": "slit", "preset": "half", "r0": 3.0, "integrator": "rkc2",
                                  "dt_over_tR": 1.0, "squeeze": 1.0}),
    "relax_x025": ("relax", {"engine": "slit", "preset": "half", "r0": 3.0, "integrator": "rkc2", "dt_over_tR": 1.0,
                             "x0": 0.25}),
    "relax_reference_x025": ("relax", {"engine": "slit", "preset": "half", "r0": 3.0, "integrator": "rkc2",
                                       "dt_over_tR": 1.0, "squeeze": 1.0, "x0": 0.25}),
}
#: the cases of the invariance spread (the first is the reference), per engine
INVARIANCE_CASES = ("inv_base", "inv_roll90", "inv_shift", "inv_shift_x", "inv_shift_z")
INVARIANCE_BIM_CASES = tuple(k.replace("inv_", "inv_bim_") for k in INVARIANCE_CASES)
INVARIANCE_BIM_M642_CASES = ("inv_bim_base_m642", "inv_bim_roll90_m642")
INVARIANCE_BIM_C015_CASES = ("inv_bim_base_C015", "inv_bim_roll90_C015")
#: each invariance group (its base first) and the key of its spread in ``derived``
INVARIANCE_GROUPS = {"invariance": INVARIANCE_CASES, "invariance_bim": INVARIANCE_BIM_CASES,
                     "invariance_bim_m642": INVARIANCE_BIM_M642_CASES,
                     "invariance_bim_C015": INVARIANCE_BIM_C015_CASES}
#: the squeeze of the relaxation's start shape across the channel (y) and along z
SQUEEZE = 1.1


def run_case(name: str, kind: str, params: dict, periods: int, relax_tR: float) -> dict:
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    if kind == "run":
        from softprop.api import run

        s = run("rbc", {**params, "periods": periods}).summary
        d0 = s["d0"]
        out = {"dx_over_d0": [v / d0 for v in s["dx"]], "v_over_u": s["v_over_u"], "dy_over_d0": s["dy_over_d0"],
               "C1": s["C1"], "T1_over_tR": s["T1_over_tR"], "shape": s["lattice"]["shape"],
               "steps": s["steps"], "engine": s["engine"]}
    elif kind == "quiescent":
        out = quiescent_frozen(params)
    else:
        out = relax(params, relax_tR)
    return {"name": name, "params": params, "periods": periods if kind == "run" else None,
            "wall_s": time.perf_counter() - t0, "date": time.strftime("%Y-%m-%d", time.gmtime()), **out}


def _slit(params: dict):
    """(config, engine, waveform) of a quasi-steady walled run (engine = slit or bim) as its module builds it."""
    import importlib

    from softprop.config import resolve_rbc_lbm as resolve

    cfg = resolve(params)
    engine = importlib.import_module(f"softprop.engines.{cfg.engine}").make(cfg)
    wf = engine.system.waveform
    return cfg, engine, wf


def quiescent_frozen(params: dict) -> dict:
    """The frozen cell's drift at u~ = 0 over one period of the waveform (heun at the engine's step)."""
    cfg, engine, wf = _slit(params)
    system, scheme = engine.system, engine.scheme
    x = engine.initial_positions()
    shape = x.copy()
    from softprop.hydro.rigid import rigid_fit

    T, h = wf.period, engine.dt
    n = max(1, math.ceil(T / h - 1e-9))
    h = T / n
    c0 = x.mean(axis=1)

    def f(t, xx):
        return system.velocity(xx, 0.0)

    for i in range(n):
        x = rigid_fit(shape, scheme.step(f, i * h, x, h)[0])
    d0 = engine.particle.d0
    disp = (x.mean(axis=1) - c0) / d0
    return {"drift_per_period_over_d0": disp.tolist(), "period_over_tR": T / cfg.t_R, "steps": n,
            "dt_over_tR": h / cfg.t_R}


def relax(params: dict, relax_tR: float, samples: int = 200) -> dict:
    """Quiescent relaxation of the squeezed cell: energy, centre and shape at ``samples`` times."""
    from softprop.hydro.integrators import RKC2

    params = dict(params)
    squeeze = params.pop("squeeze", SQUEEZE)
    cfg, engine, wf = _slit(params)
    system, p = engine.system, engine.particle
    x = engine.initial_positions()
    c = x.mean(axis=1, keepdims=True)
    x = np.ascontiguousarray(c + np.diag([1.0, squeeze, 1.0 / squeeze]) @ (x - c))
    h = cfg.engine_config.dt_over_tR * cfg.t_R
    rate = system.max_rate(x)
    scheme = RKC2.for_rate(h, rate)
    n = max(samples, math.ceil(relax_tR * cfg.t_R / h))
    every = max(1, n // samples)
    n = every * samples

    def f(t, xx):
        return system.velocity(xx, 0.0)

    t_s, e_s, c_s, dy_s, dz_s = [0.0], [p.energy(x)], [x.mean(axis=1).tolist()], [float(np.ptp(x[1]))], \
        [float(np.ptp(x[2]))]
    for i in range(n):
        x = scheme.step(f, i * h, x, h)[0]
        if (i + 1) % every == 0:
            t_s.append((i + 1) * h / cfg.t_R)
            e_s.append(p.energy(x))
            c_s.append(x.mean(axis=1).tolist())
            dy_s.append(float(np.ptp(x[1])))
            dz_s.append(float(np.ptp(x[2])))
    d0 = p.d0
    e = np.array(e_s)
    cc = np.array(c_s)
    q = len(t_s) * 3 // 4
    rises = np.diff(e)
    late = np.linalg.norm(cc[-1] - cc[q]) / d0 / (t_s[-1] - t_s[q])
    return {"t_over_tR": t_s, "energy": e_s, "centre": c_s, "extent_y": dy_s, "extent_z": dz_s, "d0": d0,
            "dt_over_tR": cfg.engine_config.dt_over_tR, "stages": scheme.stages, "rate_tR": rate * cfg.t_R,
            "squeeze": squeeze, "energy_reference": p.energy(engine.initial_positions()),
            "energy_drop": float(e[0] - e[-1]),
            "energy_max_rise_over_drop": float(max(rises.max(), 0.0) / (e[0] - e[-1])),
            "centre_total_over_d0": float(np.linalg.norm(cc[-1] - cc[0]) / d0),
            "late_drift_over_d0_per_tR": float(late), "late_window_tR": t_s[-1] - t_s[q]}


def derived(res: dict) -> dict:
    """The floor numbers of the cases present in ``res``."""
    out = {}
    for k in ("frozen_slit", "frozen_slit_halfdt", "frozen_slit_T87", "frozen_lbm", "frozen_bim"):
        if k in res:  # the last period's (the lattice's first holds the build-up of the cell's own flow)
            out[k] = abs(res[k]["dx_over_d0"][-1])
    for k in ("frozen_slit_quiescent", "frozen_slit_quiescent_x025", "frozen_bim_quiescent",
              "frozen_bim_quiescent_x025"):
        if k in res:
            out[k] = abs(res[k]["drift_per_period_over_d0"][0])
    for key, cases in INVARIANCE_GROUPS.items():
        inv = [res[k] for k in cases if k in res]
        if len(inv) >= 2 and cases[0] in res:
            steps = np.array([r["dx_over_d0"] for r in inv])
            out[f"{key}_spread_over_d0"] = (steps.max(axis=0) - steps.min(axis=0)).tolist()
            out[f"{key}_spread_relative"] = ((steps.max(axis=0) - steps.min(axis=0)) / np.abs(steps[0])).tolist()
    for k in ("relax", "relax_reference", "relax_x025", "relax_reference_x025"):
        if k in res:
            out[f"{k}_late_drift_over_d0_per_tR"] = res[k]["late_drift_over_d0_per_tR"]
    return out


def _g(v) -> str:
    return "-" if v is None else f"{v:+.3g}"


#: the run cases of each engine's floor table, with what they are
WHAT = {
    "slit": {"frozen_slit": "frozen cell, slit, T1 = 10 t_R (heun, auto step 0.117 t_R)",
             "frozen_slit_halfdt": "the same at half the step (0.0587 t_R)",
             "frozen_slit_T87": "the same at the paper's T1 = 87 t_R",
             "frozen_lbm": "frozen cell, lattice (start=periodic), T1 = 10 t_R",
             "inv_base": "slit, C1 = 0.03, T1 = 87 t_R", "inv_roll90": "the same, mesh rolled 90 deg",
             "inv_shift": "the same, x0 = z0 = 0.5 dx", "inv_shift_x": "the same, x0 = 0.5 dx",
             "inv_shift_z": "the same, z0 = 0.5 dx"},
    "bim": {"frozen_bim": "frozen cell, bim, 162 nodes, T1 = 10 t_R (rkc2 at 0.25 t_R)",
            "inv_bim_base": "bim, 162 nodes, C1 = 0.03, T1 = 87 t_R (`bim_r45_C03_m162`'s protocol)",
            "inv_bim_roll90": "the same, mesh rolled 90 deg", "inv_bim_shift": "the same, x0 = z0 = 0.5 dx",
            "inv_bim_shift_x": "the same, x0 = 0.5 dx", "inv_bim_shift_z": "the same, z0 = 0.5 dx",
            "inv_bim_base_m642": "`inv_bim_base` at 642 nodes", "inv_bim_roll90_m642": "the same, mesh rolled 90 deg",
            "inv_bim_base_C015": "`inv_bim_base` at C1 = 0.015 (`bim_r45_C015_m162`'s protocol)",
            "inv_bim_roll90_C015": "the same, mesh rolled 90 deg"},
}
#: where each engine's table lives
DOCS_OF = {"slit": DOCS, "bim": ROOT / "docs" / "bim.md"}


def table(data: dict, engine: str = "slit") -> str:
    """The markdown table of docs/slit.md (``engine = slit``: the slit and lattice cases) or docs/bim.md
    (``bim``), "The numerical floor", from the JSON ``data``."""
    res = data["cases"]
    rows = ["| case | what | step per period (d0) | volume, area drift per period | wall (s) |",
            "| --- | --- | --- | --- | --- |"]
    what = WHAT[engine]
    for k, lab in what.items():
        if k not in res:
            continue
        r = res[k]
        sh = r["shape"]
        rows.append(f"| `{k}` | {lab} | " + ", ".join(f"{v:+.3e}" for v in r["dx_over_d0"])
                    + f" | {_g(sh['volume_drift_per_period'])}, {_g(sh['area_drift_per_period'])} | "
                    f"{r['wall_s']:.0f} |")
    for key in (f"frozen_{engine}_quiescent", f"frozen_{engine}_quiescent_x025"):
        if key not in res:
            continue
        r = res[key]
        at = f", x0 = {r['params']['x0']:g} dx" if "x0" in r["params"] else ""
        rows.append(f"| `{key}` | frozen cell, {engine}{at}, u~ = 0 for one period ({r['period_over_tR']:.0f} t_R)"
                    " | " + ", ".join(f"{v:+.3e}" for v in r["drift_per_period_over_d0"])
                    + f" (x, y, z) | - | {r['wall_s']:.0f} |")
    lines = ["\n".join(rows)]
    d = data.get("floor", {})
    for key, cases in INVARIANCE_GROUPS.items():
        if (key == "invariance") != (engine == "slit") or f"{key}_spread_over_d0" not in d:
            continue
        lines.append("Invariance spread (max - min of the step over " + ", ".join(
            f"`{k}`" for k in cases if k in res) + "), per period: " + ", ".join(
            f"{v:.3e} d0 ({100 * q:.2f}% of the step)" for v, q in zip(d[f"{key}_spread_over_d0"],
                                                                   d[f"{key}_spread_relative"])) + ".")
    for key in (("relax", "relax_reference", "relax_x025", "relax_reference_x025") if engine == "slit" else ()):
        if key not in res:
            continue
        r = res[key]
        start = "the reference shape" if r.get("squeeze", SQUEEZE) == 1 else \
            f"y stretched by {r.get('squeeze', SQUEEZE):g}, z by its inverse"
        if "x0" in r["params"]:
            start += f", x0 = {r['params']['x0']:g} dx"
        ref = f" (the reference's {r['energy_reference']:.5g})" if "energy_reference" in r else ""
        lines.append(f"Quiescent relaxation (`{key}`: r0 = 3, from {start}, {len(r['energy']) - 1} samples over "
                     f"{r['t_over_tR'][-1]:.0f} t_R, rkc2 at {r['dt_over_tR']:g} t_R with {r['stages']} stages): "
                     f"energy {r['energy'][0]:.5g} -> {r['energy'][-1]:.5g}{ref}, largest rise between samples "
                     f"{r['energy_max_rise_over_drop']:.2e} of the drop; extents y, z {r['extent_y'][0]:.3f}, "
                     f"{r['extent_z'][0]:.3f} -> {r['extent_y'][-1]:.3f}, {r['extent_z'][-1]:.3f} dx; centre moved "
                     f"{r['centre_total_over_d0']:.2e} d0 in all, {r['late_drift_over_d0_per_tR']:.2e} d0/t_R over "
                     f"the last {r['late_window_tR']:.0f} t_R.")
    # the machine line carries the date of the last case written to the JSON, by any engine; the cases' own dates
    # (recorded since 2026-12-25) say when this table's runs were made
    dates = sorted({res[k]["date"] for k in res if "date" in res[k] and (k in what or k.startswith(f"frozen_{engine}"))})
    when = f"; this table's cases dated {dates[0]}" + (f" to {dates[-1]}" if len(dates) > 1 else "") if dates else ""
    lines.append(f"Generated from `{data.get('json', 'benchmarks/data/floor.json')}` "
                 f"({data.get('machine', '')}{when}).")
    return "\n\n".join(lines)


def update_docs(data: dict, engine: str = "slit", path: Path | None = None) -> None:
    path = DOCS_OF[engine] if path is None else path
    text = path.read_text()
    i, j = text.index(BEGIN), text.index(END)
    path.write_text(text[:i + len(BEGIN)] + "\n" + table(data, engine) + "\n" + text[j:])


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--periods", type=int, default=2)
    ap.add_argument("--relax-tR", type=float, default=1000.0)
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--json", default=str(JSON))
    ap.add_argument("--table", action="store_true", help="print the table of the JSON and exit")
    ap.add_argument("--update-docs", action="store_true", help="rewrite the table in docs/slit.md and exit")
    a = ap.parse_args(argv)
    path = Path(a.json)
    data = json.loads(path.read_text()) if path.exists() else {"cases": {}}
    if a.table or a.update_docs:
        engines = [e for e in WHAT if e == "slit" or any(k in data["cases"] for k in WHAT[e])]
        for e in engines:
            if a.update_docs:
                update_docs(data, e)
            else:
                print(table(data, e))
        return data
    names = [n for n in a.cases.split(",") if n]
    unknown = set(names) - set(CASES)
    if unknown:
        ap.error(f"unknown cases {sorted(unknown)}; known: {', '.join(CASES)}")
    jobs = [(n, *CASES[n], a.periods, a.relax_tR) for n in names]

    def save(r):  # after every case: a long run keeps what it has measured
        if path.exists():  # another batch on the same JSON may have saved cases since this one started
            data["cases"] = {**json.loads(path.read_text())["cases"], **data["cases"]}
        data["cases"][r["name"]] = r
        print(r["name"], {k: v for k, v in r.items() if k in ("dx_over_d0", "drift_per_period_over_d0",
                                                              "late_drift_over_d0_per_tR", "wall_s")}, flush=True)
        data["floor"] = derived(data["cases"])
        data["json"] = str(path.relative_to(ROOT)) if path.is_absolute() and ROOT in path.parents else str(path)
        data["machine"] = (f"{platform.node()}, {os.cpu_count()} cores shared with other jobs, last written "
                           f"{time.strftime('%Y-%m-%d', time.gmtime())}")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(data, indent=1))

    if a.jobs > 1:
        with ProcessPoolExecutor(a.jobs) as ex:
            for fut in as_completed([ex.submit(run_case, *j) for j in jobs]):
                save(fut.result())
    else:
        for j in jobs:
            save(run_case(*j))
    print(json.dumps(data.get("floor", {}), indent=1))
    return data


if __name__ == "__main__":
    main()
