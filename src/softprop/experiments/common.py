"""Shared pieces of the figure experiments: presets, sweep points, and running a figure's sweep.

Every figure module defines ``points(params) -> list[Point]`` (the sweep, each point with its complete resolved
parameter set), ``assemble(params, results) -> dict`` (the figure's data from the points' results, ``None`` for a
failed point), ``checks(res) -> list`` (the paper's claims about the figure, tested on the data), and
``plot(res, out_dir)``. ``run(params)`` runs the sweep in this process; ``softprop reproduce`` runs all figures'
points together on Dask with the point cache.
"""
from __future__ import annotations

import dataclasses

from softprop.config import RunConfig
from softprop.particles.capsule import edge_for_radius, paper_radius
from softprop.simulate import simulate

# the quick capsule keeps the paper's r0 = 6.63 and bead size a = 0.2 b on the 162-node mesh
_QUICK_B = edge_for_radius(paper_radius(), 2)

#: numerical presets per model for sweeps. 'quick' keeps the paper's physics (same r0, moduli, flow) on a
#: coarser mesh (capsule: 162 nodes, b rescaled so that r0 = 6.63 stays) with adaptive steps and the
#: fast-forward; 'full' keeps the paper's mesh.
PRESETS = {
    "quick": {
        "minimal": dict(integrator="dopri5", rtol=1e-8, fast_forward=1e-4, periods=2),
        "ring": dict(integrator="dopri5", rtol=1e-8, fast_forward=1e-4, periods=2),
        "capsule": dict(integrator="dopri5", rtol=1e-6, fast_forward=1e-4, periods=2, subdivisions=2, b=_QUICK_B,
                        a=0.2 * _QUICK_B),
    },
    "full": {
        "minimal": dict(integrator="dopri5", rtol=1e-9, periods=10),
        "ring": dict(integrator="dopri5", rtol=1e-9, periods=5),
        "capsule": dict(integrator="dopri5", rtol=1e-7, fast_forward=1e-5, periods=4),
    },
}

KEEP = ("model", "C1", "C2", "d0", "t_R", "dx", "dx_over_d0", "v_over_u", "dy_over_d0", "steps", "wall_s",
        "fast_forward")


def point(model: str, overrides: dict, preset: str = "quick") -> dict:
    """Run one sweep point (Stokesian model) and keep the summary keys a figure needs."""
    cfg = RunConfig.from_flat(model, {**PRESETS[preset][model], **overrides})
    s = simulate(cfg)
    out = {k: s[k] for k in KEEP}
    out["u1"] = cfg.flow.u1
    out["A"] = cfg.flow.A
    return out


def _resolve_point(model: str, overrides: dict, preset: str = "quick") -> dict:
    cfg = RunConfig.from_flat(model, {**PRESETS[preset][model], **overrides})
    return {"model": model, **dataclasses.asdict(cfg)}


point.resolve = _resolve_point


def stokes_point(model: str, overrides: dict, preset: str, group: str, label: str = ""):
    """A sweep Point for :func:`point`, keyed by the run's complete resolved configuration."""
    from softprop.sweep import Point

    kw = {"model": model, "overrides": overrides, "preset": preset}
    return Point("softprop.experiments.common:point", kw, resolved=_resolve_point(**kw), group=group,
                 label=label or f"{model} " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                                        for k, v in overrides.items()))


def point_flat(model: str, preset: str = "quick", **values) -> dict:
    """:func:`point` with flat keyword parameters (convenient for ``softprop.sweep`` grids)."""
    return point(model, values, preset)


point_flat.resolve = lambda model, preset="quick", **values: _resolve_point(model, values, preset)


def run_figure(mod, params: dict | None = None, cache_dir=None, client=None, workers: int = 1) -> dict:
    """Run a figure module's sweep and assemble its data (in-process by default)."""
    from softprop.sweep import run_points

    params = dict(params or {})
    cache_dir = cache_dir or params.pop("cache_dir", None)
    pts = mod.points(params)
    sw = run_points(pts, cache_dir=cache_dir, client=client, workers=workers)
    res = mod.assemble(params, sw.results())
    res["failed_points"] = [{k: r.get(k) for k in ("label", "params", "error", "traceback")} for r in sw.failed]
    res["checks"] = mod.checks(res)
    return res


def check(claim: str, observed: str, agrees: bool | None) -> dict:
    """One of the paper's claims about a figure, tested on the computed data (None: cannot be decided)."""
    return {"claim": claim, "observed": observed, "agrees": agrees}


def u1_for_C1(model: str, C1: float, preset: str = "quick", **kw) -> float:
    """Forward amplitude giving capillary number C1 for the model's (preset) geometry."""
    cfg = RunConfig.from_flat(model, {**PRESETS[preset][model], **kw})
    p = cfg.particle.make_particle()
    t_R = p.relaxation_time(cfg.fluid.eta)
    return C1 * cfg.flow.w**2 / (2.0 * p.r0 * t_R)


STYLE = {"capsule": ("tab:blue", "--", "o"), "ring": ("tab:red", ":", "s"), "minimal": ("k", "-.", "^")}


def subplots(*args, figsize=None, **kw):
    """(figure, axes) on matplotlib's object API: no pyplot state, no display, the caller's backend untouched."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize)
    return fig, fig.subplots(*args, **kw)


def series_axes(res: dict, xkey: str):
    """A new figure with every model's simulated Delta x / d0 against ``xkey`` (the series of a sweep)."""

    fig, ax = subplots(figsize=(5.5, 4))
    for model, pts in res["series"].items():
        c, ls, m = STYLE.get(model, ("gray", "-", "x"))
        ax.plot([p[xkey] for p in pts], [p["dx_over_d0"] for p in pts], ls=ls, marker=m, color=c,
                label=f"{model} (simulation)")
    ax.axhline(0, color="gray", lw=0.5)
    ax.set_ylabel(r"$\Delta x / d_0$")
    return fig, ax


def save(fig, out_dir, name: str):
    """Write NAME.png and NAME.pdf into out_dir; returns the paths."""
    from pathlib import Path

    from softprop.io.atomic import savefig

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    paths = [out / f"{name}.png", out / f"{name}.pdf"]
    for p in paths:
        savefig(fig, p, dpi=130)
    return paths
