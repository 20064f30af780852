"""Cost of one evaluation of the slit single layer (hydro/bim_slit.py) against the slit engine's immersed boundary
(SlitStokes + peskin4 spreading/interpolation) for the same mesh (docs/bim.md, "The slit walls").

    python -m benchmarks.bim_slit [--subdivisions 3,4] [--repeat 3] [--json PATH]

The geometry is the walled RBC's on the slit engine's grid (dx = 1): a sphere of radius r0 = 9 on the mid-plane,
walls at +-ny/2 with ny = 48 (confinement r0 / h = 0.375), periodic box 144 x 144 (3 ny, as
benchmarks/sphere_walls.py). The density is smooth and force-free in the mean (a membrane's). Per mesh:

* bim, alpha = 0.5 (alpha dx = 0.5, the local range cutoff/alpha = 8 dx): the time split into local (the
  singular, near and far faces within range, with images), spread (Gaussians to the grid), solve (SlitStokes on
  the planes and columns they touch), interpolate, global (the last three) and total;
* bim, alpha = cutoff / margin = 0.27 (the smallest the walls allow: a longer local range, a better resolved
  Gaussian);
* ib: the slit engine's disturbance velocity (ImmersedBoundary.spread, SlitStokes.solve_view on the kernel's
  planes and columns, ImmersedBoundary.interpolate), as hydro/slit.SlitSystem.disturbance does it;
* free: the free-space single layer (hydro/bim.SingleLayer), the direct O(N^2) sum, for scale.

Times are the best of ``--repeat`` after one warm-up call, on one thread (NUMBA_NUM_THREADS=1 is set here).

    python -m benchmarks.bim_slit --volume [--subdivisions 2,3] [--T1-over-tR 5] [--dt-over-tR 0.25]
        [--sections 2] [--corrections area,none] [--static 2,3,4] [--static-only] [--append] [--json-volume PATH]

The volume correction of :class:`~softprop.hydro.bim_slit.SlitBimSystem` (docs/bim.md "Volume correction"):
the walled RBC of preset quick (r0 = 4.5, 48 x 24 x 48) with the volume penalty off (kV_over_kS = 1e-6), one
period of its waveform at T1 = ``--T1-over-tR`` t_R, stepped by RKC2 at 0.25 t_R (the engine's default step;
stages from the membrane's largest rate at the start, as the engine) with the correction on (metric
``area``) and off. Per mesh: the volume change over the period, the forward v/u~ (centroid displacement over
the forward section / (u1 T1)) and Dy/d0 at the forward section's end, and the correction's size relative to
the disturbance velocity (mean and max over the evaluations); and first, at one fixed deformed shape per mesh
(``--static``), the correction's size and the flux of the local and grid parts (:func:`correction_sizes`).
Writes benchmarks/data/bim_volume.json (``--static-only``: the fixed-shape part into the existing file). The
2562-node rows of docs/bim.md are ``--subdivisions 4 --sections 1 --static '' --json-volume
benchmarks/data/bim_volume_2562.json`` (the forward section only).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
JSON = ROOT / "benchmarks" / "data" / "bim_slit.json"
JSON_VOLUME = ROOT / "benchmarks" / "data" / "bim_volume.json"
R0, NY, BOX = 9.0, 48, 144


def _best(fn, repeat):
    """The shortest of ``repeat`` timed calls of fn, after one warm-up call (seconds)."""
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def measure(sub: int, repeat: int = 3) -> dict:
    from softprop.hydro.bim import SingleLayer, nodal_areas, sphere_mesh
    from softprop.hydro.bim_slit import SlitSingleLayer
    from softprop.hydro.slit import SlitStokes
    from softprop.lbm.ibm import ImmersedBoundary

    v, faces = sphere_mesh(sub, R0)
    x = np.ascontiguousarray(v + np.array([[BOX / 2], [0.0], [BOX / 2]]))
    f = np.sin(2.0 * v / R0) + 0.5 * np.cos(3.0 * v[[1, 2, 0]] / R0)
    f -= (f * nodal_areas(x, faces)).sum(1, keepdims=True) / nodal_areas(x, faces).sum()  # force-free
    row = {"subdivisions": sub, "nodes": int(x.shape[1]), "faces": int(faces.shape[0]), "r0": R0, "ny": NY,
           "box": BOX}
    W = NY / 2
    margin = W - R0
    for label, alpha in (("bim_a0.5", 0.5), ("bim_amin", 4.0 / margin)):
        op = SlitSingleLayer(faces, W, (BOX, BOX), 1.0, alpha)
        timings = []
        op(x, f)
        for _ in range(repeat):
            op(x, f)
            timings.append(dict(op.last_timing))
        best = min(timings, key=lambda t: t["total"])
        row[label] = {"alpha": alpha, "cutoff_over_alpha": op.rc, **{k: best[k] for k in
                                                                      ("local", "spread", "solve", "interpolate",
                                                                       "global", "total")}}
    solver = SlitStokes(BOX, NY, BOX, eta=1.0)
    ib = ImmersedBoundary(NY, "peskin4")
    field = solver.field()
    F = f * nodal_areas(x, faces)

    def ib_eval():
        sup = ib.support(x, field.shape)
        ib.clear(None, field, support=sup)
        ib.spread(F, x, field, support=sup)
        width = sup.weights.shape[1]
        cols = np.unique((sup.start[0][None, :] + np.arange(width)[:, None]) % BOX)
        u = solver.solve_view(field, planes=(int(sup.start[1].min()), int(sup.start[1].max()) + width), columns=cols)
        return ib.interpolate(u, x, support=sup)

    row["ib"] = {"total": _best(ib_eval, repeat)}
    free = SingleLayer(faces)
    row["free"] = {"total": _best(lambda: free(x, f), repeat)}
    return row


def quick_system(sub: int, T1_over_tR: float, correction, kV_over_kS: float = 1e-6):
    """(config, SlitBimSystem, start positions) of preset quick at ``sub`` subdivisions, the penalty as given
    (the operator as the engine builds it: softprop.engines.bim.make)."""
    from softprop.config import resolve_rbc_lbm
    from softprop.hydro.bim_slit import SlitBimSystem, SlitSingleLayer, default_alpha

    cfg = resolve_rbc_lbm({"preset": "quick", "engine": "bim", "subdivisions": sub, "kV_over_kS": kV_over_kS,
                           "T1_over_tR": T1_over_tR})
    particle = cfg.make_particle()
    op = SlitSingleLayer(particle.faces, half_gap=0.5 * cfg.ny, box=(cfg.Sx, cfg.Sz), dx=1.0,
                         alpha=default_alpha(0.5 * cfg.ny, cfg.r0), mu=cfg.eta)
    system = SlitBimSystem(particle, op, cfg.make_waveform(), volume_correction=correction)
    return cfg, system, np.ascontiguousarray(particle.instance(cfg.start_origin(), cfg.start_rotation()))


def period_run(sub: int, T1_over_tR: float, correction, dt_over_tR: float = 0.25, sections: int = 2,
               restore: bool = False) -> dict:
    """One period (its first ``sections`` sections) of preset quick's waveform on SlitBimSystem by RKC2 (see the
    module docstring); ``restore``: the positions projected back onto the step's starting volume after each step
    (:func:`softprop.hydro.bim_slit.restore_volume`, what the engine would do after an accepted step)."""
    from softprop.hydro.bim_slit import restore_volume
    from softprop.hydro.integrators import RKC2
    from softprop.models.particles.mesh import volume

    cfg, system, x = quick_system(sub, T1_over_tR, correction)
    faces = system.op.faces
    rate = system.max_rate(x)
    system.n_eval = 0
    V0, t_start = volume(x, faces), time.perf_counter()
    sizes, out = [], {}
    for sec in system.waveform.sections()[:sections]:
        n = int(np.ceil((sec.t1 - sec.t0) / (dt_over_tR * cfg.t_R) - 1e-9))
        h = (sec.t1 - sec.t0) / n
        scheme = RKC2.for_rate(h, rate)
        xc0 = x[0].mean()

        def f(t, y):
            v = system.velocity(y, sec.amplitude)
            sizes.append(system.last_correction)
            return v

        for k in range(n):
            Vs = volume(x, faces)
            x = np.ascontiguousarray(scheme.step(f, sec.t0 + k * h, x, h)[0])
            if restore:
                x = restore_volume(x, faces, Vs)
        if sec.index == 0:
            out["v_over_u_forward"] = (x[0].mean() - xc0) / (sec.amplitude * (sec.t1 - sec.t0))
            out["dy_over_d0_forward"] = float(np.ptp(x[1]) / (2 * cfg.r0))
        out.setdefault("stages", []).append(scheme.stages)
    out.update({"subdivisions": sub, "nodes": int(x.shape[1]), "correction": correction, "T1_over_tR": T1_over_tR,
                "dt_over_tR": dt_over_tR, "sections": sections, "restore": restore,
                "volume_change": volume(x, faces) / V0 - 1.0, "evaluations": system.n_eval,
                "correction_mean": float(np.mean(sizes)), "correction_max": float(np.max(sizes)),
                "wall_s": time.perf_counter() - t_start})
    return out


def correction_sizes(sub: int, eps: float = 0.15) -> dict:
    """The volume correction at one fixed shape per mesh: preset quick's RBC deformed by the smooth map
    x -> x + eps r0 (0.5 (y/r0)^2 + 0.3 (z/r0), 0.4 (x/r0)(z/r0), 0.2 (x/r0)) about its centre (the same
    continuum surface at every mesh), its membrane forces (kV off). For the disturbance velocity u_d (the slit
    single layer of the forces), the plane Poiseuille flow u_p at u~ = u1 and their sum: the removed mean normal
    velocity |g.u| / sum|g_a| and the correction max|du| (metric area; ``nodes_metric_max``: the plain node
    metric's), each relative to max|u_d| (u_d, total) or max|u_p| (u_p); and the disturbance's signed flux
    split into the local and the grid part, at the engine's grid (dx = 1) and at dx = 1/2 (``parts``)."""
    from softprop.hydro.bim import volume_gradient
    from softprop.hydro.bim_slit import volume_projection

    cfg, system, x = quick_system(sub, 5.0, "area")
    c = x.mean(axis=1, keepdims=True)
    q = (x - c) / cfg.r0
    x = np.ascontiguousarray(x + eps * cfg.r0 * np.stack([0.5 * q[1] ** 2 + 0.3 * q[2], 0.4 * q[0] * q[2],
                                                          0.2 * q[0]]))
    faces = system.op.faces
    ud = system.disturbance(x, system.particle.forces(x, np.zeros_like(x)))
    up = np.zeros_like(x)
    up[0] = cfg.u1 * (1.0 - (x[1] / system.op.W) ** 2)
    g = volume_gradient(x, faces)
    gsum = float(np.sqrt((g * g).sum(0)).sum())
    row = {"subdivisions": sub, "nodes": int(x.shape[1]), "eps": eps}
    for name, u, scale in (("disturbance", ud, ud), ("poiseuille", up, up), ("total", ud + up, ud)):
        w, rate = volume_projection(x, faces, u)
        norm = float(np.sqrt((scale * scale).sum(0)).max())
        row[name] = {"mean_normal": abs(rate) / gsum / norm,
                     "correction_max": float(np.sqrt(((w - u) ** 2).sum(0)).max()) / norm,
                     "nodes_metric_max": float(np.sqrt(((volume_projection(x, faces, u, "nodes")[0] - u) ** 2)
                                                       .sum(0)).max()) / norm}
    # the disturbance's flux by part (signed, / (sum|g_a| max|u_d|)) on the engine's grid and one twice as fine
    from softprop.hydro.bim import nodal_areas
    from softprop.hydro.bim_slit import SlitSingleLayer

    f = system.particle.forces(x, np.zeros_like(x)) / nodal_areas(x, faces)
    op = system.op
    norm = float(np.sqrt((ud * ud).sum(0)).max())
    row["parts"] = {}
    for dx in (1.0, 0.5):
        ul, ug = SlitSingleLayer(faces, op.W, (op.Lx, op.Lz), dx, op.alpha, mu=op.mu).parts(x, f)
        row["parts"][str(dx)] = {k: float((g * u).sum()) / gsum / norm for k, u in
                                 (("local", ul), ("global", ug), ("total", ul + ug))}
    return row


def volume_tables(data: dict, fine: dict | None = None) -> tuple[str, str]:
    """docs/bim.md's two volume tables (markdown) from the JSON of ``--volume`` (and of the 2562-node rows)."""
    head = ("| nodes | removed mean normal velocity / u_d,max | largest correction / u_d,max (area; nodes metric) | "
            "local part's flux, dx = 1 | grid part's, dx = 1 | total, dx = 1/2 (local; grid) |\n"
            "| --- | --- | --- | --- | --- | --- |")
    lines = [head]
    for r in data["static"]:
        p1, p2 = r["parts"]["1.0"], r["parts"]["0.5"]
        d = r["disturbance"]
        lines.append(f"| {r['nodes']} | {d['mean_normal']:.2e} | {d['correction_max']:.2e}"
                     f" ({d['nodes_metric_max']:.2e}) | {p1['local']:+.2e} | {p1['global']:+.2e} | "
                     f"{p2['total']:+.2e} ({p2['local']:+.2e}; {p2['global']:+.2e}) |")
    static = "\n".join(lines)
    lines = ["| nodes | section(s) | correction | volume change | forward v/u~ | Dy/d0 (forward end) | largest "
             "correction / u_d,max: mean, max over the evaluations | right-hand sides | wall (s) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in data["rows"] + ([] if fine is None else fine["rows"]):
        name = "restore" if r.get("restore") else (r["correction"] or "off")
        secs = "period" if r.get("sections", 2) == 2 else "forward"
        corr = "" if r["correction"] is None else f"{r['correction_mean']:.2e}, {r['correction_max']:.2e}"
        lines.append(f"| {r['nodes']} | {secs} (dt {r.get('dt_over_tR', 0.25):g} t_R) | {name} | "
                     f"{r['volume_change']:+.2e} | {r['v_over_u_forward']:.7f} | {r['dy_over_d0_forward']:.6f} | "
                     f"{corr} | {r['evaluations']} | {r['wall_s']:.0f} |")
    return static, "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--subdivisions", default="3,4")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--json", default=str(JSON))
    ap.add_argument("--volume", action="store_true", help="the volume correction's runs instead of the cost")
    ap.add_argument("--T1-over-tR", type=float, default=5.0)
    ap.add_argument("--json-volume", default=str(JSON_VOLUME))
    ap.add_argument("--static", default="2,3,4", help="subdivisions of the fixed-shape correction sizes")
    ap.add_argument("--dt-over-tR", type=float, default=0.25)
    ap.add_argument("--sections", type=int, default=2, help="1: the forward section only")
    ap.add_argument("--corrections", default="area,none",
                    help="comma-separated: area, nodes, none, restore (area + the post-step restoration)")
    ap.add_argument("--append", action="store_true", help="add the rows to the existing --json-volume file")
    ap.add_argument("--docs", action="store_true",
                    help="write docs/bim.md's volume tables from benchmarks/data/bim_volume*.json and stop")
    ap.add_argument("--static-only", action="store_true",
                    help="recompute the fixed-shape sizes only, into the existing --json-volume file")
    a = ap.parse_args(argv)
    if a.docs:
        from benchmarks.common import write_marked_block

        fine = JSON_VOLUME.with_name("bim_volume_2562.json")
        static, runs = volume_tables(json.loads(JSON_VOLUME.read_text()),
                                     json.loads(fine.read_text()) if fine.exists() else None)
        write_marked_block(ROOT / "docs" / "bim.md", "bim-volume-static", static)
        write_marked_block(ROOT / "docs" / "bim.md", "bim-volume-runs", runs)
        return None
    if a.volume:
        subs = [int(s) for s in (a.subdivisions if a.subdivisions != "3,4" else "2,3").split(",")]
        static = []
        for sub in (int(s) for s in a.static.split(",") if s):
            static.append(correction_sizes(sub))
            print(json.dumps(static[-1]), flush=True)
        if a.static_only:
            data = json.loads(Path(a.json_volume).read_text())
            data.update({"static": static, "static_date": datetime.date.today().isoformat(),
                         "static_load_average": os.getloadavg()[0]})
            Path(a.json_volume).write_text(json.dumps(data, indent=1))
            return data
        rows = []
        for sub in subs:
            for c in a.corrections.split(","):
                corr = {"none": None, "restore": "area"}.get(c, c)
                rows.append(period_run(sub, a.T1_over_tR, corr, a.dt_over_tR, a.sections, restore=c == "restore"))
                print(json.dumps(rows[-1]), flush=True)
        for r in rows:
            r["load_average"] = os.getloadavg()[0]
        data = {"date": datetime.date.today().isoformat(), "threads": os.environ.get("NUMBA_NUM_THREADS"),
                "load_average": os.getloadavg()[0], "static": static, "rows": rows}
        if a.append:
            old = json.loads(Path(a.json_volume).read_text())
            old["rows"] = old["rows"] + rows
            data = old
        Path(a.json_volume).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json_volume).write_text(json.dumps(data, indent=1))
        return data
    rows = []
    for sub in (int(s) for s in a.subdivisions.split(",")):
        row = measure(sub, a.repeat)
        rows.append(row)
        print(json.dumps(row), flush=True)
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
