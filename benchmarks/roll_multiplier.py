"""The roll multiplier of a walled row's periodic state, measured directly at any mesh (docs/orbit.md "The roll
multiplier against the mesh").

    python -m benchmarks.roll_multiplier --case bim_r45_C03 [--state FOLDER] [--eps 1e-4] [--periods 2]
    python -m benchmarks.roll_multiplier --docs          # docs/orbit.md's block from the JSON

The orbit search of ``bim_r45_C03_m162`` (162 nodes) found one Floquet multiplier outside the unit circle,
1.0060, whose Ritz vector is 99.9% a rigid rotation of the cell about the flow axis x (a roll; ``softprop orbit``'s
``modes``). For the continuum cell that mode is neutral (the disc faces the flow, its symmetry axis is x: a material
rotation about it changes nothing), so the reading was that the mesh's anisotropy shifts it off 1. The test of
that reading is the same multiplier on a finer mesh, where a full search (~18 maps) is out of reach; this script
measures the one multiplier alone, in the mode's own symmetry class.

The state x (a row's checkpoint at a period's end, or an orbit's) is mirror-symmetric in y and in z (the walls'
mid-plane, the slit's z; :func:`softprop.apps.orbit.mirror_symmetries` finds the node permutations). A roll by
eps about x through the centroid is antisymmetric under both mirrors, and the period map P commutes with them, so
the part of P(R_eps x) antisymmetric under a mirror is (P(R_eps x) - P(R_-eps x)) / 2: a central difference in
eps (error O(eps^3)) from one map. Its projection on the roll field e_x x (x - c) gives the roll angle after one
period, theta_1; a second period from that image gives theta_2. theta_1 / eps is the multiplier times the roll
field's share of the mode (the Ritz vector is 99.9% rigid: a bias of ~1e-3), theta_2 / theta_1 the multiplier
itself once the fast modes of the class (the deformation's 0.005) have decayed. Both mirrors give the estimate;
their difference is the measurement's own floor, as is the non-roll share of the antisymmetric part.

The maps are kept under ``studies/orbits/roll_<case>/maps`` (the orbit's store: keyed by the configuration and
the input's bytes), so a killed measurement resumes by period. Results go to benchmarks/data/roll_multiplier.json,
one row per (case, state).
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
JSON = ROOT / "benchmarks" / "data" / "roll_multiplier.json"
DOC = ROOT / "docs" / "orbit.md"
MARK = "roll-multiplier"


def roll_field(x: np.ndarray) -> np.ndarray:
    """e_x x (x - c), (3, N): the velocity of a unit rigid rotation about the x axis through x's centroid."""
    r = x - x.mean(axis=1, keepdims=True)
    return np.stack([np.zeros(x.shape[1]), -r[2], r[1]])


def rolled(x: np.ndarray, eps: float) -> np.ndarray:
    """x (3, N) rotated rigidly by eps (radians) about the x axis through its centroid."""
    c = x.mean(axis=1, keepdims=True)
    r = x - c
    ce, se = math.cos(eps), math.sin(eps)
    out = r.copy()
    out[1] = ce * r[1] - se * r[2]
    out[2] = se * r[1] + ce * r[2]
    return np.ascontiguousarray(out + c)


def antisymmetric(y: np.ndarray, axis: int, perm: np.ndarray) -> np.ndarray:
    """The part of y (3, N) antisymmetric under the mirror of ``axis`` through y's centroid, with the symmetric
    state's node permutation ``perm`` (node perm[i] mirrored is node i)."""
    c = y[axis].mean()
    m = y[:, perm].copy()
    m[axis] = 2.0 * c - m[axis]
    return 0.5 * (y - m)


def roll_angle(y: np.ndarray, axis: int, perm: np.ndarray) -> tuple[float, float]:
    """(roll angle about x of y's part antisymmetric under ``axis``'s mirror, the share of that part's squared norm
    that is not the roll). The angle is atan of the antisymmetric part's projection on the symmetric part's roll
    field: a rigid roll by theta of a symmetric state splits into cos(theta) times it and sin(theta) times its roll
    field, so a pure roll reads back exactly."""
    a = antisymmetric(y, axis, perm)
    r = roll_field(y - a)
    k = float((a * r).sum() / (r * r).sum())
    theta = math.atan(k)
    rest = a - k * r
    total = float((a * a).sum())
    return theta, (float((rest * rest).sum()) / total if total > 0 else 0.0)


def load_state(folder: Path) -> tuple[np.ndarray, int]:
    with np.load(folder / "checkpoint.npz", allow_pickle=False) as d:
        return np.ascontiguousarray(d["x"], dtype=np.float64), int(d["period"])


def measure(case: str, state: Path | None = None, eps: float = 1e-4, periods: int = 2, log=print) -> dict:
    """The roll multiplier of ``case``'s state (default its row's checkpoint, studies/walled_runs/<case>); see the
    module docstring."""
    from benchmarks.walled_controls import params_of
    from softprop.apps import orbit

    folder = state if state is not None else ROOT / "studies" / "walled_runs" / case
    x, period = load_state(folder)
    pm = orbit.build("rbc", params_of(case))
    if x.shape != (3, pm.engine.particle.n_beads):
        raise SystemExit(f"state: {folder} holds {x.shape[1]} nodes, case {case} has {pm.engine.particle.n_beads}")
    d0 = pm.d0
    mirrors = dict(orbit.mirror_symmetries(x, x, d0))
    if set(mirrors) != {1, 2}:
        raise SystemExit(f"state: {folder}'s state is not mirror-symmetric in y and z (found {sorted(mirrors)})")
    pm.cache_dir = ROOT / "studies" / "orbits" / f"roll_{case}" / "maps"
    pm.cache_dir.mkdir(parents=True, exist_ok=True)
    pm.log = log
    t0 = time.perf_counter()
    y = rolled(x, eps)
    thetas = {1: [eps], 2: [eps]}
    rests = {1: [], 2: []}
    walls, replayed = [], []
    for k in range(periods):
        t1, before = time.perf_counter(), pm.replayed
        y = pm(y, f"roll period {k + 1}")
        walls.append(time.perf_counter() - t1)
        replayed.append(pm.replayed > before)
        for a, perm in mirrors.items():
            th, rest = roll_angle(y, a, perm)
            thetas[a].append(th)
            rests[a].append(rest)
        log(f"roll: period {k + 1}: theta / eps = {thetas[1][-1] / eps:.7f} (y), {thetas[2][-1] / eps:.7f} (z)")
    est = {}
    for a, name in ((1, "y"), (2, "z")):
        th = thetas[a]
        est[name] = {"theta_over_eps": [t / eps for t in th[1:]],
                     "ratios": [th[i + 1] / th[i] for i in range(len(th) - 1)], "non_roll_share": rests[a]}
    # the last period's ratio: theta_1 / eps after one period (biased by the roll field's share of the mode)
    last = [est[n]["ratios"][-1] for n in ("y", "z")]
    return {"case": case, "state": str(folder.relative_to(ROOT)) if folder.is_relative_to(ROOT) else str(folder),
            "state_period": period, "nodes": int(x.shape[1]), "eps": eps, "periods": periods, "mirrors": est,
            "multiplier": float(np.mean(last)), "mirror_spread": float(abs(last[0] - last[1])),
            "maps_computed": pm.computed, "maps_replayed": pm.replayed, "period_wall_s": walls,
            "period_replayed": replayed, "wall_s": time.perf_counter() - t0,
            "date": datetime.date.today().isoformat(), "threads": os.environ.get("NUMBA_NUM_THREADS", "")}


def read(path: Path = JSON) -> list[dict]:
    return json.loads(path.read_text())["rows"] if path.is_file() else []


def write_row(row: dict, path: Path = JSON) -> None:
    """Add ``row`` (replacing the same case, state and eps). A row whose maps were replayed keeps the wall time of
    the run that computed them (per period; the replay's own is milliseconds)."""
    key = (row["case"], row["state"], row["eps"])
    old = next((r for r in read(path) if (r["case"], r["state"], r["eps"]) == key), None)
    walls = list(row["period_wall_s"])
    if old is not None:
        # a row from before the per-period walls: its one computed period's wall is the row's
        kept = old.get("period_wall_s") or ([old["wall_s"]] if old.get("maps_computed") == 1 == old["periods"] else [])
        for i, w in enumerate(kept[:len(walls)]):
            if row["period_replayed"][i]:
                walls[i] = w
    row = {**row, "period_wall_s": walls, "wall_s": float(sum(walls))}
    rows = [r for r in read(path) if (r["case"], r["state"], r["eps"]) != key]
    rows.append(row)
    rows.sort(key=lambda r: (r["nodes"], r["case"], r["state"], r["eps"]))
    path.write_text(json.dumps({"about": "benchmarks/roll_multiplier.py: the roll multiplier of a walled state "
                                         "(docs/orbit.md)", "rows": rows}, indent=1) + "\n")


def orbit_reference(row: dict) -> float | None:
    """The orbit search's own leading multiplier where the row's state is an orbit folder's (orbit.json)."""
    p = ROOT / row["state"] / "orbit.json"
    if not p.is_file():
        return None
    mults = json.loads(p.read_text()).get("multipliers") or []
    return max((m["abs"] for m in mults), default=None)


def block(rows: list[dict]) -> str:
    lines = ["| case | nodes | state | eps | theta_1 / eps (y; z) | theta_2 / theta_1 (y; z) | multiplier | "
             "the search's | non-roll share | maps | wall (s) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        m = r["mirrors"]
        ref = orbit_reference(r)
        first = f"{m['y']['theta_over_eps'][0]:.5f}; {m['z']['theta_over_eps'][0]:.5f}"
        ratio = (f"{m['y']['ratios'][-1]:.5f}; {m['z']['ratios'][-1]:.5f}" if r["periods"] > 1 else "")
        share = max(max(m[n]["non_roll_share"]) for n in ("y", "z"))
        state = f"`{r['state']}` ({'the orbit' if ref is not None else f'period {r["state_period"]}'})"
        lines.append(f"| `{r['case']}` | {r['nodes']} | {state} | {r['eps']:g} | {first} | {ratio} | "
                     f"{r['multiplier']:.5f}{'' if r['periods'] > 1 else ' (theta_1 / eps)'} | "
                     f"{'' if ref is None else f'{ref:.5f}'} | {share:.1e} | "
                     f"{r['maps_computed'] + r['maps_replayed']} | {r['wall_s']:.0f} |")
    dates = sorted({r["date"] for r in rows})
    lines += ["", f"Generated from `benchmarks/data/roll_multiplier.json` (`python -m benchmarks.roll_multiplier "
                  f"--docs`; one thread, {', '.join(dates)})."]
    return "\n".join(lines)


def update_docs(path: Path = DOC, rows: list[dict] | None = None) -> None:
    from benchmarks.common import write_marked_block

    write_marked_block(path, MARK, block(read() if rows is None else rows))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", help="a walled_controls case (its run keys)")
    ap.add_argument("--state", type=Path, help="a folder with checkpoint.npz (default the case's row)")
    ap.add_argument("--eps", type=float, default=1e-4, help="the roll (radians)")
    ap.add_argument("--periods", type=int, default=2)
    ap.add_argument("--docs", action="store_true", help="regenerate docs/orbit.md's block only")
    args = ap.parse_args()
    if args.docs:
        update_docs()
        return
    if not args.case:
        ap.error("--case is required (or --docs)")
    if not (0 < args.eps < 0.1):
        raise SystemExit(f"--eps: must be in (0, 0.1) radians, got {args.eps}")
    if args.periods < 1:
        raise SystemExit(f"--periods: must be >= 1, got {args.periods}")
    state = args.state.resolve() if args.state is not None else None
    row = measure(args.case, state, args.eps, args.periods)
    write_row(row)
    print(json.dumps({k: row[k] for k in ("case", "nodes", "multiplier", "mirror_spread", "wall_s")}))


if __name__ == "__main__":
    main()
