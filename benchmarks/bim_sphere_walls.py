"""A rigid sphere translating on the mid-plane between the slit walls, by the slit single layer (issue 41, checks:
"rigid sphere between two walls (translating)"), against Faxen's two-wall series.

    python -m benchmarks.bim_sphere_walls [--json PATH]     # run the missing cases (resumable), then the table
    python -m benchmarks.bim_sphere_walls --table           # the markdown block of the JSON
    python -m benchmarks.bim_sphere_walls --update-docs     # rewrite that block in docs/bim.md

K = 6 pi mu a U / F at lambda = a / W = 0.25, 0.375, 0.5 (W the half gap; box 6 W, the isolated sphere's plane-mean
mode; :func:`softprop.apps.experiments.validation.translating_sphere_bim`). Per lambda the mesh is refined at
alpha dx = 0.5 (162 / 642 / 2562 nodes) and the grid at 162 nodes (alpha dx 0.5 -> 0.25). The continuum estimate
is the mesh's Richardson value at its observed order plus the grid's correction 4/3 (K(0.25) - K(0.5)) (its
second order). Faxen's series (``softprop/data/faxen_two_walls.csv``) is a reflection series truncated after
lambda^5: exact to O(lambda^6), so the difference from it must grow with lambda at least as fast as a high power
(an error in a wall reflection the series keeps would grow like lambda to lambda^3). Ganatos, Pfeffer & Weinbaum's
exact values (1980) were not found in the stored literature.
"""
from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "benchmarks" / "data" / "bim_sphere_walls.json"
DOCS = ROOT / "docs" / "bim.md"
MARK = "bim-sphere-walls"
LAMBDAS = (0.25, 0.375, 0.5)
#: (subdivisions, alpha dx) per lambda: the mesh at alpha dx = 0.5, the grid at 162 nodes
RESOLUTIONS = ((2, 0.5), (3, 0.5), (4, 0.5), (2, 0.25))
#: the grid's correction again at 642 nodes: how far the 162-node correction carries to the finer meshes
EXTRA = ((3, 0.25),)


def case_name(lam: float, sub: int, adx: float) -> str:
    return f"lam{lam:g}_s{sub}_adx{adx:g}"


def faxen(lam: float) -> float:
    """Faxen's K at ``lam``, interpolated in the packaged table (the series tabulated at 0.025 steps)."""
    import numpy as np

    from softprop.apps.experiments.validation import load_reference

    t = load_reference("faxen_two_walls.csv")
    return float(np.interp(lam, t["lambda"], t["K"]))


def analyse(cases: dict) -> list[dict]:
    """Per lambda: the meshes' K, the observed mesh order, the grid's correction, the continuum estimate, Faxen's
    value and the difference; then the growth exponent of the difference between successive lambdas."""
    out = []
    for lam in LAMBDAS:
        K = {(s, a): cases[case_name(lam, s, a)]["K"] for s, a in RESOLUTIONS if case_name(lam, s, a) in cases}
        if len(K) < len(RESOLUTIONS):
            continue
        d1, d2 = K[2, 0.5] - K[3, 0.5], K[3, 0.5] - K[4, 0.5]
        p = math.log2(d1 / d2) if d1 * d2 > 0 else None
        mesh = K[4, 0.5] - d2 / (2.0 ** p - 1.0) if p else None
        grid = (K[2, 0.25] - K[2, 0.5]) * 4.0 / 3.0
        ext = mesh + grid if mesh is not None else None
        fx = faxen(lam)
        fine = cases.get(case_name(lam, 3, 0.25))
        out.append({"lam": lam, "K_meshes": [K[2, 0.5], K[3, 0.5], K[4, 0.5]], "mesh_order": p,
                    "K_grid_025": K[2, 0.25], "grid_correction": grid,
                    "grid_correction_642": None if fine is None else (fine["K"] - K[3, 0.5]) * 4.0 / 3.0,
                    "K_extrapolated": ext, "faxen": fx, "difference": None if ext is None else ext / fx - 1.0})
    for a, b in zip(out, out[1:]):
        if a["difference"] and b["difference"] and a["difference"] * b["difference"] > 0:
            b["growth_exponent"] = math.log(b["difference"] / a["difference"]) / math.log(b["lam"] / a["lam"])
    return out


def _f(v, fmt: str) -> str:
    return "" if v is None else format(v, fmt)


def table(data: dict) -> str:
    """docs/bim.md's block from the JSON (a lambda whose mesh differences change sign gets no order and no
    extrapolation)."""
    rows = analyse(data["cases"])
    lines = ["| λ = a/W | K, 162 / 642 / 2562 nodes | mesh order | K at alpha dx = 0.25 (162) | grid correction, "
             "162; 642 nodes | extrapolated | Faxén series | difference | growth of the difference (exponent in λ, "
             "from the previous λ) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        g = r.get("growth_exponent")
        lines.append(f"| {r['lam']:g} | {' / '.join(f'{k:.5f}' for k in r['K_meshes'])} | "
                     f"{'' if r['mesh_order'] is None else format(r['mesh_order'], '.2f')} | {r['K_grid_025']:.5f} | "
                     f"{r['grid_correction']:+.2e}; "
                     f"{'' if r['grid_correction_642'] is None else format(r['grid_correction_642'], '+.2e')} | "
                     f"{_f(r['K_extrapolated'], '.5f')} | {r['faxen']:.5f} | "
                     f"{'' if r['difference'] is None else format(100 * r['difference'], '+.2f') + '%'} | "
                     f"{'' if g is None else format(g, '.1f')} |")
    lines.append("")
    lines.append(f"Generated from `benchmarks/data/bim_sphere_walls.json` ({data.get('machine', '')}).")
    return "\n".join(lines)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", default=str(JSON))
    ap.add_argument("--table", action="store_true", help="print the markdown block of the JSON and stop")
    ap.add_argument("--update-docs", action="store_true", help="rewrite docs/bim.md's block from the JSON and stop")
    a = ap.parse_args(argv)
    path = Path(a.json)
    data = json.loads(path.read_text()) if path.exists() else {"cases": {}}
    if a.table or a.update_docs:
        if a.update_docs:
            from benchmarks.common import write_marked_block

            write_marked_block(DOCS, MARK, table(data))
        print(table(data))
        return data
    import datetime

    from softprop.apps.experiments.validation import translating_sphere_bim

    for lam in LAMBDAS:
        for sub, adx in RESOLUTIONS + EXTRA:
            name = case_name(lam, sub, adx)
            if name in data["cases"]:
                continue
            r = translating_sphere_bim(lam, sub, adx)
            print(name, f"K = {r['K']:.6f}", f"{r['wall_s']:.0f} s", flush=True)
            data["cases"][name] = r
            data["machine"] = f"{os.cpu_count()} cores shared with other jobs, one thread, {datetime.date.today()}"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(data, indent=1))
    print(table(data))
    return data


if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    main()
