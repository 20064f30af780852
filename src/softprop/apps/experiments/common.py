"""Shared pieces of the figure experiments: presets, sweep points, and running a figure's sweep.

Every figure module defines ``points(params) -> list[Point]`` (the sweep, each point with its complete resolved
parameter set), ``assemble(params, results) -> dict`` (the figure's data from the points' results, ``None`` for a
failed point), ``checks(res) -> list`` (the paper's claims about the figure, tested on the data), and
``plot(res, out_dir)``. ``run(params)`` runs the sweep in this process; ``softprop reproduce`` runs all figures'
points together on Dask with the point cache. The points themselves (one run -> one row) are in
:mod:`softprop.core.points`, shared with the sorting planner.
"""
from __future__ import annotations

import numpy as np

from softprop.analysis.observables import velocity_for_capillary
from softprop.config import RunConfig
from softprop.engines import DEFAULT_WALLED, FIGURE_ENGINE, walled_engines
from softprop.engines import get as engine_spec
from softprop.core.points import model_presets

def run_figure(mod, params: dict | None = None, cache_dir=None, client=None, workers: int = 1) -> dict:
    """Run a figure module's sweep and assemble its data (in-process by default)."""
    from softprop.core.sweep import run_points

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
    cfg = RunConfig.from_flat(model, {**model_presets()[preset][model], **kw})
    p = cfg.particle.make_particle()
    t_R = p.relaxation_time(cfg.fluid.eta)
    return velocity_for_capillary(C1, p.r0, t_R, cfg.flow.w)


#: the engine of the walled figures (Figs. 1 and 5, the sickle example's walled estimate) unless a figure's table
#: sets ``engine``: the slit engine runs the paper's T1 = 87 t_R at r0 = 4.5 in minutes per point, where the
#: lattice's quick preset affords only T1 = 10 t_R (decision 41)
WALLED_FIGURE_ENGINE = FIGURE_ENGINE
def walled_figure_preset(engine: str, quick: bool) -> str:
    """The ``softprop run rbc`` preset of a walled figure on ``engine`` (its registry entry's ``figure_presets``):
    slit quick is the paper's groups at half resolution (r0 = 4.5, 642 nodes, T1 = 87 t_R), full the paper's
    lattice (r0 = 9); the lattice keeps its quick preset (r0 = 4.5, 162 nodes, T1 = 10 t_R)."""
    from softprop.errors import ParameterError

    presets = engine_spec(engine).figure_presets
    if presets is None:
        raise ParameterError("engine", f"{engine} has no walled figure presets (its registry entry's "
                                       "figure_presets); set preset")
    return presets[0 if quick else 1]


def walled_values(params: dict, drop: tuple = ()) -> dict:
    """The ``softprop run rbc`` values of a walled figure's parameters: ``engine`` (default
    :data:`WALLED_FIGURE_ENGINE`), the preset of (engine, quick) from :func:`walled_figure_preset` unless the
    table names one, then the table's other keys except ``drop`` (the figure's own, not the run's)."""
    from softprop.config import RBC_LBM_GROUP_PRESETS
    from softprop.errors import ParameterError
    from softprop.config.lattice import GROUP_SETS

    engine = params.get("engine", WALLED_FIGURE_ENGINE)
    if engine not in walled_engines():
        raise ParameterError("engine", f"must be one of {', '.join(walled_engines())}, got {engine!r}")
    preset = params.get("preset") or walled_figure_preset(engine, bool(params.get("quick", True)))
    rest = {k: v for k, v in params.items() if k not in ("quick", "cache_dir", "engine", "preset", *drop)}
    if preset in RBC_LBM_GROUP_PRESETS:
        # a lattice value in an earlier lattice figure's table: say what to set on this preset instead
        for group, key in GROUP_SETS.items():
            if key == "u1":
                group = "C1"  # the flow's strength over the membrane's (Re is the lattice's, not the slit's)
            if key in rest:
                raise ParameterError(key, f"the walled figures' {preset!r} preset ({engine} engine) is set by its "
                                          f"groups: set {group} instead, or set preset = \"quick\" or engine = "
                                          "\"lbm\" to give lattice values")
    return {"preset": preset, "engine": engine, **rest}


def walled_label(res_or_row: dict) -> str:
    """'slit Stokes, r0 = 4.5, T1 = 87 t_R' for a walled run's row (its ``method``, ``params`` and groups)."""
    from softprop.apps.sorting import walled_methods

    m = res_or_row.get("method", DEFAULT_WALLED)
    return (f"{walled_methods().get(m, m)}, r0 = {float(res_or_row['params']['r0']):g}, "
            f"T1 = {float(res_or_row['T1_over_tR']):.0f} t_R")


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

    from softprop.io.atomic import safe_mkdir, savefig

    out = safe_mkdir(Path(out_dir))
    fig.tight_layout()
    paths = [out / f"{name}.png", out / f"{name}.pdf"]
    for p in paths:
        savefig(fig, p, dpi=130)
    return paths


def draw_outline(ax, x, faces, d0: float, kind: str = "section", color="k", label=None, centre=True):
    """Draw a membrane's outline in the x-y plane, lengths in d0: ``section`` (the cut by the mid-plane
    z = z_c) or ``silhouette`` (the projection seen along z). ``centre`` puts x_c at 0."""
    from matplotlib.collections import LineCollection

    from softprop.analysis.shape import section_segments, silhouette_segments

    x = np.ascontiguousarray(np.asarray(x, float))
    faces = np.asarray(faces, np.int64)
    segs = section_segments(x, faces, axis=2) if kind == "section" else silhouette_segments(x, faces, view_axis=2)
    shift = np.array([x[0].mean() if centre else 0.0, 0.0])
    ax.add_collection(LineCollection((segs - shift) / d0, colors=color, linewidths=1.4, label=label))
    ax.set_aspect("equal")
    ax.autoscale_view()


def draw_mesh_3d(ax, x, faces, d0: float, color="tab:red"):
    """A shaded 3-D view of a membrane (lengths in d0, centred) on a 3-D axes, rendered without a display."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    x = np.asarray(x, float)
    p = ((x - x.mean(axis=1, keepdims=True)) / d0).T
    tris = p[np.asarray(faces, np.int64)]
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-300
    light = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    shade = 0.35 + 0.65 * np.clip(n @ light, 0, 1)
    from matplotlib.colors import to_rgb

    base = np.array(to_rgb(color))
    ax.add_collection3d(Poly3DCollection(tris, facecolors=shade[:, None] * base[None], edgecolors="none"))
    lim = 0.55
    ax.set_xlim(-lim, lim)
    ax.set_ylim(-lim, lim)
    ax.set_zlim(-lim, lim)
    ax.set_box_aspect((1, 1, 1))
    ax.set_xlabel(r"$x/d_0$", fontsize=7)
    ax.set_ylabel(r"$y/d_0$", fontsize=7)
    ax.set_zlabel(r"$z/d_0$", fontsize=7)
    ax.tick_params(labelsize=6)


def legend_outside(ax, **kw):
    """A legend beside the axes (never over the data)."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, fontsize=8, frameon=False,
                     **kw)
