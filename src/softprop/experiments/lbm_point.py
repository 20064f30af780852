"""The sweep point of the lattice-Boltzmann figures: one RBC run in the walled channel.

Figs. 1 and 5 and the sorting estimate share it: a point is keyed by the complete resolved
:class:`~softprop.lbm.run.RbcLbmConfig`, so Fig. 1's run is the chi = 0.38 point of Fig. 5 at the preset's u1 and
is computed once.
"""
from __future__ import annotations

import dataclasses
import tempfile
from pathlib import Path

import numpy as np

KEEP = ("C1", "C2", "chi", "d0", "t_R", "T1_over_tR", "dx_over_d0", "dx_over_d0_mean", "dx", "dx_minima",
        "v_over_u", "dy_over_d0", "volume_change", "steps", "mlups", "wall_s", "fast_forward", "params")


def rbc_point(values: dict, work_dir: str | None = None) -> dict:
    """Run one RBC (``softprop run rbc`` parameters) and return its summary, x_c(t) and two shapes.

    Parameters
    ----------
    values : dict
        Flat parameters as for ``softprop run rbc`` (``preset`` plus overrides).
    work_dir : str, optional
        Where the run checkpoints after every period; a killed sweep resumes the point from there.
    """
    from softprop.io.hdf5 import read_trajectory
    from softprop.lbm.run import resolve, simulate_rbc

    cfg = resolve(values)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(work_dir) if work_dir else Path(tmp)
        s = simulate_rbc(cfg, out_dir=out)
        tr = read_trajectory(out / "trajectory.h5")
    T = cfg.T1 * (1 + cfg.A)
    T1 = cfg.T1
    snaps, st = tr["snapshots"], tr["snapshot_time"]
    last = cfg.periods - 1
    i_fwd = int(np.argmin(np.abs(st - (last * T + 0.95 * T1))))
    i_bwd = int(np.argmin(np.abs(st - (last * T + 0.95 * T))))
    x0 = tr["centre"][0, 0]
    row = {k: s[k] for k in KEEP}
    row.update(u1=cfg.u1, A=cfg.A, t_over_T=(tr["time"] / T).tolist(),
               xc_over_d0=((tr["centre"][:, 0] - x0) / s["d0"]).tolist(),
               minima_t_over_T=(tr["minima_t"] / T).tolist(),
               minima_over_d0=((tr["minima_x"] - x0) / s["d0"]).tolist(),
               shape_forward=snaps[i_fwd].tolist(), shape_backward=snaps[i_bwd].tolist())
    return row


def _resolve(values: dict, work_dir: str | None = None) -> dict:
    from softprop.lbm.run import resolve

    return {"model": "rbc", **dataclasses.asdict(resolve(values))}


rbc_point.resolve = _resolve


def lbm_point(values: dict, group: str, label: str):
    """A sweep Point for :func:`rbc_point`."""
    from softprop.sweep import Point

    return Point("softprop.experiments.lbm_point:rbc_point", {"values": values}, resolved=_resolve(values),
                 label=label, group=group)
