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
period, theta_1; a second period from that image gives theta_2. theta_1 / eps is a Rayleigh quotient of the
period map's Jacobian along the rigid roll: it differs from the multiplier by the roll field's overlap with the
class's other modes, which the roll field's share of the mode does not predict (the Jacobian is not normal;
+1.4e-4 measured at 162 nodes). theta_2 / theta_1 is the multiplier itself once the class's faster modes have
decayed (the image after one period is already the mode's shape: its non-roll share is the same after two). The
two mirrors give the same vector by construction; ``mirror_difference`` (|a_y - a_z| / |a|, the antisymmetric
parts' difference, which an error breaking the class would show) is the measurement's round-off check.
``state_residual_over_d0`` is the state's own distance from periodicity: the image's symmetric part less the
state, after the translation along x and z, max over the nodes (the symmetric part is P(x) to O(eps^2)).

The maps are kept under ``studies/orbits/roll_<case>/maps`` (the orbit's store: keyed by the configuration and
the input's bytes), so a killed measurement resumes by period. Results go to benchmarks/data/roll_multiplier.json,
one row per (case, state, eps, periods).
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
    """(node positions (3, N), periods run) of ``folder``/checkpoint.npz; a missing or foreign file is one
    SystemExit naming --state."""
    path = folder / "checkpoint.npz"
    if not path.is_file():
        raise SystemExit(f"--state: must be a folder with a checkpoint.npz, got {folder}")
    try:
        with np.load(path, allow_pickle=False) as d:
            x, period = np.ascontiguousarray(d["x"], dtype=np.float64), int(d["period"])
    except (KeyError, ValueError, OSError) as e:
        raise SystemExit(f"--state: {path} is no run state with node positions x and a period ({e})") from None
    if x.ndim != 2 or x.shape[0] != 3:
        raise SystemExit(f"--state: {path}'s x must be (3, N) node positions, got shape {x.shape}")
    return x, period


def measure(case: str, state: Path | None = None, eps: float = 1e-4, periods: int = 2, log=print,
            store: Path | None = None) -> dict:
    """The roll multiplier of ``case``'s state (default its row's checkpoint, studies/walled_runs/<case>); see the
    module docstring. The maps are kept under ``store``/roll_<case>/maps (default studies/orbits)."""
    from benchmarks.walled_controls import CASES, params_of
    from softprop.apps import orbit
    from softprop.errors import ParameterError

    if case not in CASES:
        raise SystemExit(f"--case: must be a case of benchmarks/walled_controls.py, got {case!r}")
    folder = state if state is not None else ROOT / "studies" / "walled_runs" / case
    x, period = load_state(folder)
    try:
        pm = orbit.build("rbc", params_of(case))
    except ParameterError as e:
        raise SystemExit(f"--case: {case} has no period map ({e})") from None
    if x.shape != (3, pm.engine.particle.n_beads):
        raise SystemExit(f"--state: {folder} holds {x.shape[1]} nodes, case {case} has "
                         f"{pm.engine.particle.n_beads}")
    d0 = pm.d0
    mirrors = dict(orbit.mirror_symmetries(x, x, d0))
    if set(mirrors) != {1, 2}:
        raise SystemExit(f"--state: {folder}'s state is not mirror-symmetric in y and z (found {sorted(mirrors)})")
    pm.cache_dir = (ROOT / "studies" / "orbits" if store is None else Path(store)) / f"roll_{case}" / "maps"
    pm.cache_dir.mkdir(parents=True, exist_ok=True)
    pm.log = log
    t0 = time.perf_counter()
    y = rolled(x, eps)
    thetas = {1: [eps], 2: [eps]}
    rests = {1: [], 2: []}
    walls, replayed, differences = [], [], []
    residual = None
    for k in range(periods):
        t1, before = time.perf_counter(), pm.replayed
        y = pm(y, f"roll period {k + 1}")
        walls.append(time.perf_counter() - t1)
        replayed.append(pm.replayed > before)
        ay, az = antisymmetric(y, 1, mirrors[1]), antisymmetric(y, 2, mirrors[2])
        differences.append(float(np.linalg.norm(ay - az) / np.linalg.norm(ay)))
        if k == 0:
            # the state's periodicity: P(x) (the symmetric part, to O(eps^2)) less x, the x and z shift removed
            dev = (y - ay) - x
            dev[[0, 2]] -= dev[[0, 2]].mean(axis=1, keepdims=True)
            residual = float(np.sqrt((dev * dev).sum(0)).max()) / d0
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
    # the last period's ratio: after one period theta_1 / eps (the Rayleigh quotient; module docstring)
    last = [est[n]["ratios"][-1] for n in ("y", "z")]
    return {"case": case, "state": str(folder.relative_to(ROOT)) if folder.is_relative_to(ROOT) else str(folder),
            "state_period": period, "nodes": int(x.shape[1]), "eps": eps, "periods": periods, "mirrors": est,
            "multiplier": float(np.mean(last)), "mirror_spread": float(abs(last[0] - last[1])),
            "mirror_difference": differences, "state_residual_over_d0": residual,
            "maps_computed": pm.computed, "maps_replayed": pm.replayed, "period_wall_s": walls,
            "period_replayed": replayed, "wall_s": time.perf_counter() - t0,
            "date": datetime.date.today().isoformat(), "threads": os.environ.get("NUMBA_NUM_THREADS", "")}


def read(path: Path = JSON) -> list[dict]:
    return json.loads(path.read_text())["rows"] if path.is_file() else []


def write_row(row: dict, path: Path = JSON) -> dict:
    """Add ``row`` (replacing the same case, state and eps). A row whose maps were replayed keeps the wall time of
    the run that computed them (per period; the replay's own is milliseconds). Returns the row as written."""
    from softprop.io.atomic import write_text

    def key_of(r):
        return r["case"], r["state"], r["eps"], r["periods"]

    key = key_of(row)
    old = next((r for r in read(path) if key_of(r) == key), None)
    walls = list(row["period_wall_s"])
    if old is not None:
        # a row from before the per-period walls: its one computed period's wall is the row's
        kept = old.get("period_wall_s") or ([old["wall_s"]] if old.get("maps_computed") == 1 == old["periods"] else [])
        for i, w in enumerate(kept[:len(walls)]):
            if row["period_replayed"][i]:
                walls[i] = w
    row = {**row, "period_wall_s": walls, "wall_s": float(sum(walls))}
    if old is not None and "wall_note" in old and all(row["period_replayed"]):
        row["wall_note"] = old["wall_note"]
    rows = [r for r in read(path) if key_of(r) != key]
    rows.append(row)
    rows.sort(key=lambda r: (r["nodes"], r["case"], r["state"], r["eps"], r["periods"]))
    write_text(path, json.dumps({"about": "benchmarks/roll_multiplier.py: the roll multiplier of a walled state "
                                          "(docs/orbit.md)", "rows": rows}, indent=1) + "\n")
    return row


def orbit_reference(row: dict) -> float | None:
    """The orbit search's own roll multiplier where the row's state is an orbit folder's (orbit.json): the
    multiplier whose mode (``modes``, :func:`softprop.apps.orbit.mode_content`) is > 90% a rotation about x and
    antisymmetric under both mirrors; None without such a mode."""
    p = ROOT / row["state"] / "orbit.json"
    if not p.is_file():
        return None
    res = json.loads(p.read_text())
    for m, c in zip(res.get("multipliers") or [], res.get("modes") or []):
        if (c and c["rotation"][0] > 0.9 and (c.get("antisymmetric_y") or 0) > 0.9
                and (c.get("antisymmetric_z") or 0) > 0.9):
            return float(m["abs"])
    return None


def block(rows: list[dict]) -> str:
    lines = ["| case | nodes | state | eps | theta_1 / eps (y; z) | theta_2 / theta_1 (y; z) | multiplier | "
             "the search's | non-roll share | mirror difference | state residual / d0 | maps | wall (s) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        m = r["mirrors"]
        ref = orbit_reference(r)
        first = f"{m['y']['theta_over_eps'][0]:.5f}; {m['z']['theta_over_eps'][0]:.5f}"
        ratio = (f"{m['y']['ratios'][-1]:.5f}; {m['z']['ratios'][-1]:.5f}" if r["periods"] > 1 else "")
        share = max(max(m[n]["non_roll_share"]) for n in ("y", "z"))
        state = f"`{r['state']}` ({'the orbit' if ref is not None else f'period {r["state_period"]}'})"
        lines.append(f"| `{r['case']}` | {r['nodes']} | {state} | {r['eps']:g} | {first} | {ratio} | "
                     f"{r['multiplier']:.5f}{'' if r['periods'] > 1 else ' (theta_1 / eps)'} | "
                     f"{'' if ref is None else f'{ref:.5f}'} | {share:.1e} | {max(r['mirror_difference']):.0e} | "
                     f"{r['state_residual_over_d0']:.1e} | "
                     f"{r['maps_computed'] + r['maps_replayed']} | {r['wall_s']:.0f} |")
    dates = sorted({r["date"] for r in rows})
    threads = sorted({r.get("threads") or "default" for r in rows})
    notes = [f"`{r['case']}`: {r['wall_note']}" for r in rows if r.get("wall_note")]
    lines += ["", f"Generated from `benchmarks/data/roll_multiplier.json` (`python -m benchmarks.roll_multiplier "
                  f"--docs`; threads: {', '.join(threads)}; {', '.join(dates)})."
                  + (" Wall times: " + "; ".join(notes) + "." if notes else "")]
    return "\n".join(lines)


def update_docs(path: Path = DOC, rows: list[dict] | None = None) -> None:
    from benchmarks.common import write_marked_block

    write_marked_block(path, MARK, block(read() if rows is None else rows))


def main() -> None:
    import sys

    try:
        _main()
    except SystemExit as e:
        if isinstance(e.code, str):
            # bad input: one line naming the parameter, exit 2 (as argparse's own refusals)
            print(e.code, file=sys.stderr)
            raise SystemExit(2) from None
        raise


def _main() -> None:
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
    if not (1e-7 <= args.eps < 0.1):
        # below ~1e-7 the roll's image (eps times the cell's radius) nears the maps' round-off
        raise SystemExit(f"--eps: must be in [1e-7, 0.1) radians, got {args.eps}")
    if args.periods < 1:
        raise SystemExit(f"--periods: must be >= 1, got {args.periods}")
    state = args.state.resolve() if args.state is not None else None
    row = write_row(measure(args.case, state, args.eps, args.periods))
    print(json.dumps({k: row[k] for k in ("case", "nodes", "multiplier", "mirror_spread", "wall_s")}))


if __name__ == "__main__":
    main()
