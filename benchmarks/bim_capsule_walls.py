"""The capsule in shear through the bim engine's slit single layer: walls far, the grid refined separately
(issue 41's check "capsule in unbounded shear, walls far"; docs/bim.md "The capsule between far walls").

    python -m benchmarks.bim_capsule_walls [--quick] [--json PATH]
    python -m benchmarks.bim_capsule_walls --docs     # docs/bim.md's table from the JSON
    python -m benchmarks.bim_capsule_walls --reanalyse  # the JSON's analysis from its runs

The capsule of :func:`softprop.apps.experiments.validation.capsule_shear_bim` (Neo-Hookean, r0 = 1, Ca = 0.2,
strain 4 from the sphere, Heun at 0.5 b mu/kS) in plane Couette flow between walls at y = +-W (W/r0 = 3, 4, 6,
8; periodic box 4W x 4W), the split from the margin W - 1.3 r0 and the grid at alpha dx = 0.5, 0.354, 0.25,
0.177 (each a factor sqrt 2), against the same capsule in unbounded shear by the free-space single layer
(bim.py), 162 nodes (and 642 at W = 4). Per wall distance: the grid-converged D by least-squares fits in
alpha dx to the first and the second power (the observed order lies between), its excess over the free-space D,
and the exponent of that excess in W (a force-free particle's wall correction is O((r0/W)^3): its stresslet's
reflection).

Writes JSON (default benchmarks/data/bim_capsule_walls.json) and prints the table.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "benchmarks" / "data" / "bim_capsule_walls.json"
#: the wall distances (units of r0), the grids (alpha dx) and the meshes of the study
GAPS = (3.0, 4.0, 6.0, 8.0)
ALPHA_DX = (0.5, 0.354, 0.25, 0.177)
#: the periodic box's check: W = 3 r0 at alpha dx = 0.5 in boxes of 2, 8/3 and 4 times the gap
BOXES = (2.0, 8.0 / 3.0, 4.0)
#: (subdivisions, the wall distances run at that mesh, the grids)
MESHES = ((2, GAPS, ALPHA_DX), (3, (4.0,), ALPHA_DX[:3]))


def extrapolate(runs: list[dict]) -> dict:
    """The grid-converged D of one (mesh, wall distance) from its runs at decreasing alpha dx (h): least-squares
    fits D = D_inf + c h^p over every grid for p = 1 and p = 2 (the grid's observed order lies between them:
    successive differences fall by 1.0-1.7 per factor sqrt 2), each fit's D_inf and RMS residual; their difference
    is the extrapolation's uncertainty."""
    import numpy as np

    runs = sorted(runs, key=lambda r: -r["alpha_dx"])
    h = np.array([r["alpha_dx"] for r in runs])
    D = np.array([r["D"] for r in runs])
    out = {"alpha_dx": h.tolist(), "D": D.tolist(), "differences": np.diff(D).tolist(), "fits": {}}
    for p in (1, 2):
        A = np.vstack([np.ones_like(h), h**p]).T
        coef, *_ = np.linalg.lstsq(A, D, rcond=None)
        out["fits"][str(p)] = {"D_inf": float(coef[0]), "rms": float(np.sqrt(np.mean((A @ coef - D) ** 2)))}
    return out


def analyse(runs: list[dict]) -> dict:
    """Per mesh: the free-space D, the extrapolated D of each wall distance (both fits), its excess over the
    free-space D, and the exponent of the excess between successive wall distances (per fit)."""
    out = {}
    for nodes in sorted({r["nodes"] for r in runs}):
        mine = [r for r in runs if r["nodes"] == nodes]
        free = next(r for r in mine if r["half_gap"] is None)
        gaps = []
        for W in sorted({r["half_gap"] for r in mine if r["half_gap"] is not None}):
            g = extrapolate([r for r in mine if r["half_gap"] == W])
            g["half_gap"] = W
            for f in g["fits"].values():
                f["excess"] = f["D_inf"] - free["D"]
            gaps.append(g)
        for a, b in zip(gaps, gaps[1:]):
            for p, f in b["fits"].items():
                e0, e1 = a["fits"][p]["excess"], f["excess"]
                if e0 > 0 and e1 > 0:
                    f["exponent"] = math.log(e0 / e1) / math.log(b["half_gap"] / a["half_gap"])
        out[str(nodes)] = {"free": free, "gaps": gaps}
    return out


def table(data: dict) -> str:
    """docs/bim.md's table (markdown) from the JSON."""
    lines = ["| nodes | W / r0 | D at alpha dx = " + " / ".join(f"{h:g}" for h in ALPHA_DX[:3])
             + f" (/ {ALPHA_DX[3]:g}) | D_inf (fit h^2; h^1) | D_inf - D_free (h^2; h^1) | exponent of the excess "
             "in W (h^2; h^1) | volume change (finest grid) |",
             "| --- | --- | --- | --- | --- | --- | --- |"]
    for nodes, a in data["analysis"].items():
        f = a["free"]
        lines.append(f"| {nodes} | free space | {f['D']:.5f} | | | | {f['volume_change']:+.2e} |")
        for g in a["gaps"]:
            runs = [r for r in data["runs"] if r["nodes"] == int(nodes) and r["half_gap"] == g["half_gap"]]
            fine = min(runs, key=lambda r: r["alpha_dx"])
            f2, f1 = g["fits"]["2"], g["fits"]["1"]
            ex = (f"{f2['exponent']:.2f}; {f1['exponent']:.2f}" if "exponent" in f2 and "exponent" in f1 else "")
            lines.append(f"| {nodes} | {g['half_gap']:g} | {' / '.join(f'{d:.5f}' for d in g['D'])} | "
                         f"{f2['D_inf']:.5f}; {f1['D_inf']:.5f} | {f2['excess']:+.5f}; {f1['excess']:+.5f} | {ex} | "
                         f"{fine['volume_change']:+.2e} |")
    return "\n".join(lines)


def box_table(data: dict) -> str:
    """docs/bim.md's box check (markdown) from the JSON."""
    lines = ["| nodes | W / r0 | alpha dx | box (r0) | D | change from the largest box |", "| --- | --- | --- | --- | --- | --- |"]
    rows = data.get("box", [])
    big = max(rows, key=lambda r: r["box"]) if rows else None
    for r in sorted(rows, key=lambda r: r["box"]):
        lines.append(f"| {r['nodes']} | {r['half_gap']:g} | {r['alpha_dx']:.3f} | {r['box']:.2f} | {r['D']:.5f} | "
                     f"{r['D'] - big['D']:+.1e} |")
    return "\n".join(lines)


def boxes(log=print) -> list[dict]:
    """The box check's runs (:data:`BOXES`)."""
    from softprop.apps.experiments.validation import capsule_shear_bim

    out = []
    for b in BOXES:
        out.append(capsule_shear_bim(half_gap=3.0, box_over_gap=b))
        log(f"box {out[-1]['box']:.2f}: D = {out[-1]['D']:.5f}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(JSON))
    ap.add_argument("--quick", action="store_true", help="162 nodes, W = 4 and 8, the three coarser grids")
    ap.add_argument("--docs", action="store_true", help="write docs/bim.md's table from the JSON and stop")
    ap.add_argument("--reanalyse", action="store_true", help="recompute the JSON's analysis from its runs and stop")
    a = ap.parse_args(argv)
    if a.reanalyse:
        data = json.loads(Path(a.json).read_text())
        data["analysis"] = analyse(data["runs"])
        if "box" not in data:
            data["box"] = boxes()
        Path(a.json).write_text(json.dumps(data, indent=1))
        print(table(data))
        return data
    if a.docs:
        from benchmarks.common import write_blocks_from_json

        write_blocks_from_json(ROOT / "docs" / "bim.md", a.json,
                               {"bim-capsule-walls": table, "bim-capsule-box": box_table})
        return None
    from softprop.apps.experiments.validation import capsule_shear_bim

    meshes = ((2, (4.0, 8.0), ALPHA_DX[:3]),) if a.quick else MESHES
    runs = []
    for sub, gaps, grids in meshes:
        runs.append(capsule_shear_bim(subdivisions=sub))
        print(f"{runs[-1]['nodes']} nodes, free space: D = {runs[-1]['D']:.5f}", flush=True)
        for W in gaps:
            for h in grids:
                r = capsule_shear_bim(subdivisions=sub, half_gap=W, alpha_dx=h)
                runs.append(r)
                print(f"{r['nodes']} nodes, W = {W:g}, alpha dx = {r['alpha_dx']:.3f} (grid {r['grid']}): "
                      f"D = {r['D']:.5f}, volume {r['volume_change']:+.2e}, {r['wall_s']:.1f} s", flush=True)
    data = {"date": datetime.date.today().isoformat(), "threads": os.environ.get("NUMBA_NUM_THREADS"),
            "Ca": 0.2, "strain": 4.0, "box_over_gap": 2.0, "margin_r0": 1.3, "runs": runs,
            "analysis": analyse(runs), "box": [] if a.quick else boxes()}
    Path(a.json).parent.mkdir(parents=True, exist_ok=True)
    Path(a.json).write_text(json.dumps(data, indent=1))
    print(table(data))
    return data


if __name__ == "__main__":
    # one thread as a script (the figures of the docs); a caller's process (a test) keeps its own numba setting
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    main()
