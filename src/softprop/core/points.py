"""Sweep points: one configured run -> one JSON-serialisable row, and the :class:`~softprop.core.sweep.Point` that
names it.

The figures (``softprop.apps.experiments``), the sorting planner (``softprop.apps.sorting``) and user sweeps share these,
so they live below all of them. Each *row* function runs one point and has a ``resolve(**kwargs)`` attribute
giving its complete resolved parameter set (the cache key); each *point* function builds the sweep Point of a
row function without running it:

============================  ===============================  ===============================================
row (runs)                    point (builds)                   what
============================  ===============================  ===============================================
:func:`model_row`             :func:`model_point`              a Stokesian model (minimal, ring, capsule) on a
                                                               sweep preset of :func:`model_presets`
:func:`model_row_flat`        (``sweep``/``grid_points``)      the same with flat keyword parameters
:func:`rbc_stokes_row`        :func:`rbc_stokes_point`         the RBC in unbounded Stokesian flow
:func:`rbc_lbm_row`           :func:`rbc_lbm_point`            the RBC in the walled lattice channel, with
                                                               x_c(t) and two shapes
============================  ===============================  ===============================================
"""
from __future__ import annotations

import functools

import numpy as np


@functools.cache
def model_presets() -> dict:
    """Numerical presets per model for sweeps (built on first use, not at import).

    ``quick`` keeps the paper's physics (same r0, moduli, flow) on a coarser mesh (capsule: 162 nodes, b rescaled
    so that r0 = 6.63 stays, a = 0.2 b) with adaptive steps and the fast-forward; ``full`` keeps the paper's mesh.
    """
    from softprop.models.particles.capsule import edge_for_radius, paper_radius

    quick_b = edge_for_radius(paper_radius(), 2)
    return {
        "quick": {
            "minimal": dict(integrator="dopri5", rtol=1e-8, fast_forward=1e-4, periods=2),
            "ring": dict(integrator="dopri5", rtol=1e-8, fast_forward=1e-4, periods=2),
            "capsule": dict(integrator="dopri5", rtol=1e-6, fast_forward=1e-4, periods=2, subdivisions=2, b=quick_b,
                            a=0.2 * quick_b),
        },
        "full": {
            "minimal": dict(integrator="dopri5", rtol=1e-9, periods=10),
            "ring": dict(integrator="dopri5", rtol=1e-9, periods=5),
            "capsule": dict(integrator="dopri5", rtol=1e-7, fast_forward=1e-5, periods=4),
        },
    }


#: summary keys a Stokesian model row keeps
MODEL_KEEP = ("model", "C1", "C2", "d0", "t_R", "dx", "dx_over_d0", "v_over_u", "dy_over_d0", "steps", "wall_s",
              "fast_forward")


def _model_config(model: str, overrides: dict, preset: str):
    from softprop.config import RunConfig

    return RunConfig.from_flat(model, {**model_presets()[preset][model], **overrides})


def model_row(model: str, overrides: dict, preset: str = "quick") -> dict:
    """Run one Stokesian model point and keep the summary keys a figure needs (plus u1, A)."""
    from softprop.core.simulate import simulate

    cfg = _model_config(model, overrides, preset)
    s = simulate(cfg)
    out = {k: s[k] for k in MODEL_KEEP}
    out["u1"] = cfg.flow.u1
    out["A"] = cfg.flow.A
    return out


def _resolve_model_row(model: str, overrides: dict, preset: str = "quick") -> dict:
    return {"model": model, **_model_config(model, overrides, preset).model_dump()}


model_row.resolve = _resolve_model_row


def model_point(model: str, overrides: dict, preset: str, group: str, label: str = ""):
    """The sweep Point of :func:`model_row`, keyed by the run's complete resolved configuration."""
    from softprop.core.sweep import Point

    kw = {"model": model, "overrides": overrides, "preset": preset}
    return Point("softprop.core.points:model_row", kw, resolved=_resolve_model_row(**kw), group=group,
                 label=label or f"{model} " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}"
                                                        for k, v in overrides.items()))


def model_row_flat(model: str, preset: str = "quick", **values) -> dict:
    """:func:`model_row` with flat keyword parameters (convenient for ``softprop.core.sweep`` grids)."""
    return model_row(model, values, preset)


model_row_flat.resolve = lambda model, preset="quick", **values: _resolve_model_row(model, values, preset)


#: numerics of the Stokesian RBC per preset: the 162-node mesh with two periods (quick), 642 nodes with three
RBC_STOKES_PRESETS = {"quick": {"subdivisions": 2, "periods": 2}, "full": {"subdivisions": 3, "periods": 3}}
RBC_STOKES_KEEP = ("C1", "C2", "chi", "d0", "t_R", "T1_over_tR", "dx", "dx_over_d0", "v_over_u", "dy_over_d0",
                   "steps", "wall_s", "fast_forward", "method")


def rbc_stokes_row(values: dict) -> dict:
    """One Stokesian RBC run (``softprop run rbc_stokes`` parameters); summary plus the flow parameters."""
    from softprop.config import RunConfig
    from softprop.core.simulate import simulate

    cfg = RunConfig.from_flat("rbc_stokes", values)
    s = simulate(cfg)
    row = {k: s[k] for k in RBC_STOKES_KEEP}
    row["params"] = {"u1": cfg.flow.u1, "T1": cfg.flow.T1, "A": cfg.flow.A, "w": cfg.flow.w,
                     "subdivisions": cfg.particle.subdivisions, **waveform_params(cfg.flow)}
    return row


#: the flow keys that, with u1, T1 and A, describe a waveform (issue 30, item 2b: a row must say which it ran)
WAVEFORM_KEYS = ("waveform", "tau_s", "u2", "levels", "durations", "table_t", "table_u", "allow_net_flow")


def waveform_params(flow) -> dict:
    """The waveform description of a resolved flow (``FlowConfig`` or a lattice config): its name and every
    shape key it has (``tau_s``, ``u2``, ``levels``, ``durations``, ``table_t``, ``table_u``), as JSON values."""
    out = {}
    for k in WAVEFORM_KEYS:
        if hasattr(flow, k):
            v = getattr(flow, k)
            out[k] = list(v) if isinstance(v, tuple) else v
    return out


def _resolve_rbc_stokes(values: dict) -> dict:
    from softprop.config import RunConfig

    return {"model": "rbc_stokes", **RunConfig.from_flat("rbc_stokes", values).model_dump()}


rbc_stokes_row.resolve = _resolve_rbc_stokes


def rbc_stokes_point(values: dict, group: str, label: str):
    """The sweep Point of :func:`rbc_stokes_row`."""
    from softprop.core.sweep import Point

    return Point("softprop.core.points:rbc_stokes_row", {"values": values}, resolved=_resolve_rbc_stokes(values),
                 label=label, group=group)


#: summary keys a lattice RBC row keeps
RBC_LBM_KEEP = ("C1", "C2", "chi", "d0", "t_R", "T1_over_tR", "dx_over_d0", "dx_over_d0_mean", "dx", "dx_minima",
                "v_over_u", "dy_over_d0", "volume_change", "steps", "mlups", "wall_s", "fast_forward", "params",
                "method")


def rbc_lbm_row(values: dict, work_dir: str | None = None) -> dict:
    """Run one RBC (``softprop run rbc`` parameters) and return its summary, x_c(t) and two shapes.

    Figs. 1 and 5 and the sorting estimate share it: a point is keyed by the complete resolved
    :class:`~softprop.config.RbcLbmConfig`, so Fig. 1's run is the chi = 0.38 point of Fig. 5 at the preset's
    u1 and is computed once.

    Parameters
    ----------
    values : dict
        Flat parameters as for ``softprop run rbc`` (``preset`` plus overrides).
    work_dir : str, optional
        Where the run checkpoints after every period (and writes its files); a killed sweep resumes the point
        from there. Without it the run writes no files (only a blow-up's last good state, as ``softprop run``
        without ``--out``): the row is made from the run's state in memory.
    """
    from softprop.core.result import Result
    from softprop.config import resolve_rbc_lbm as resolve
    from softprop.core.walled import execute_rbc

    cfg = resolve(values)
    state, s = execute_rbc(cfg, out_dir=work_dir or None)
    tr = Result(s, state).trajectory()
    T = cfg.period
    T1 = cfg.T1
    # the rows keep the kernels' (3, N) shapes, as every cached row before them
    snaps, st = np.transpose(tr["position"], (0, 2, 1)), tr["snapshot_time"]
    last = cfg.periods - 1
    i_fwd = int(np.argmin(np.abs(st - (last * T + 0.95 * T1))))
    i_bwd = int(np.argmin(np.abs(st - (last * T + 0.95 * T))))
    x0 = tr["centre"][0, 0]
    row = {k: s[k] for k in RBC_LBM_KEEP}
    row.update(u1=cfg.u1, A=cfg.A, t_over_T=(tr["time"] / T).tolist(),
               xc_over_d0=((tr["centre"][:, 0] - x0) / s["d0"]).tolist(),
               minima_t_over_T=(tr["minima_t"] / T).tolist(),
               minima_over_d0=((tr["minima_x"] - x0) / s["d0"]).tolist(),
               shape_forward=snaps[i_fwd].tolist(), shape_backward=snaps[i_bwd].tolist())
    return row


def _resolve_rbc_lbm(values: dict, work_dir: str | None = None) -> dict:
    from softprop.config import resolve_rbc_lbm as resolve

    return {"model": "rbc", **resolve(values).as_dict()}


rbc_lbm_row.resolve = _resolve_rbc_lbm


def rbc_lbm_point(values: dict, group: str, label: str):
    """The sweep Point of :func:`rbc_lbm_row`."""
    from softprop.core.sweep import Point

    return Point("softprop.core.points:rbc_lbm_row", {"values": values}, resolved=_resolve_rbc_lbm(values), label=label,
                 group=group)
