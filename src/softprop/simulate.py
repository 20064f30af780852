"""Run one configured Stokesian simulation and summarise it (the JSON contract).

:func:`simulate` is what ``softprop run`` calls: build the particle type, flow
and mobility from a :class:`~softprop.config.RunConfig`, integrate, and return
a summary dict with ``model, params, d0, C1, C2, t_R, dx, dx_minima, dx_over_d0,
v_over_u, dy, steps, wall_s, ...``. With ``out_dir`` it checkpoints after every
period (a killed run resumes where it stopped) and writes the trajectory (HDF5),
the summary (JSON) and a plot of x_c(t).
"""
from __future__ import annotations

import hashlib
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from softprop.analysis.observables import capillary_number, net_steps_minima, net_steps_stroboscopic
from softprop.config import RunConfig
from softprop.hydro.mobility import Mobility
from softprop.hydro.stokesian import DriverOptions, RunState, StokesianSystem, run


def build_system(cfg: RunConfig) -> StokesianSystem:
    particle = cfg.particle.make_particle()
    waveform = cfg.flow.make_waveform()
    waveform.check_zero_mean(cfg.flow.allow_net_flow)
    mobility = Mobility(cfg.numerics.mobility, cfg.fluid.eta, particle.radius)
    return StokesianSystem(particle, cfg.flow.make_profile(), waveform, mobility)


def driver_options(cfg: RunConfig) -> DriverOptions:
    n = cfg.numerics
    return DriverOptions(integrator=n.integrator, dt=n.dt, rtol=n.rtol, fast_forward=n.fast_forward,
                         samples_per_period=cfg.output.samples_per_period,
                         snapshot_every=cfg.output.snapshot_every, max_steps=n.max_steps)


def params_hash(cfg: RunConfig) -> str:
    """Hash of the resolved parameter set without ``periods`` (identifies a checkpoint).

    ``periods`` is left out so that a longer run of the same system resumes from
    a shorter one's checkpoint.
    """
    flat = {k: v for k, v in cfg.flat().items() if k != "periods"}
    blob = json.dumps(flat, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def _atomic_savez(path: Path, **arrays) -> None:
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, **arrays)
    os.replace(tmp, path)


def simulate(cfg: RunConfig, out_dir: str | os.PathLike | None = None, progress=None, resume: bool = True) -> dict:
    """Run ``cfg`` and return its summary dict (see module docstring)."""
    system = build_system(cfg)
    particle = system.particle
    t_R = particle.relaxation_time(cfg.fluid.eta)
    cfg.warn_regime(t_R, particle.max_stiffness(), system.mobility.zeta)
    opts = driver_options(cfg)
    out = Path(out_dir) if out_dir is not None else None
    state = None
    h = params_hash(cfg)
    ckpt = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        ckpt = out / "checkpoint.npz"
        if resume and ckpt.exists():
            with np.load(ckpt, allow_pickle=False) as d:
                if str(d["params_hash"]) == h and int(d["period"]) <= cfg.numerics.periods:
                    state = RunState.from_arrays(dict(d))

    def on_period(s: RunState):
        if ckpt is not None:
            _atomic_savez(ckpt, params_hash=np.array(h), **s.to_arrays())

    def on_blowup(s: RunState):
        path = (out / "last_good_state.npz") if out is not None else Path("softprop-last-good-state.npz")
        _atomic_savez(path, params_hash=np.array(h), **s.to_arrays())
        return str(path)

    t0 = time.perf_counter()
    state = run(system, cfg.numerics.periods, opts, state=state, on_period=on_period, on_blowup=on_blowup,
                progress=progress)
    wall = time.perf_counter() - t0
    summary = summarise(cfg, system, state, wall)
    if out is not None:
        from softprop.io.hdf5 import write_trajectory
        from softprop.io.summary import write_summary

        write_trajectory(out / "trajectory.h5", state, cfg.flat(), summary)
        write_summary(out / "summary.json", summary)
        if system.particle.faces is not None:
            from softprop.io.vtk import write_membrane_series, write_membrane_vtu

            arr = state.to_arrays()
            write_membrane_vtu(out / "final.vtu", system.particle, state.x)
            write_membrane_series(out / "membrane.xdmf", system.particle, arr["snap_t"], arr["snap_x"])
        try:
            from softprop.experiments.plots import plot_centre

            plot_centre(state.to_arrays(), summary, out / "xc.png")
        except ImportError:  # pragma: no cover - matplotlib is a dependency
            pass
    return summary


def summarise(cfg: RunConfig, system: StokesianSystem, state: RunState, wall_s: float) -> dict:
    particle = system.particle
    t_R = particle.relaxation_time(cfg.fluid.eta)
    d0 = particle.d0
    w = cfg.flow.w
    arr = state.to_arrays()
    dx = net_steps_stroboscopic(arr["strobe_x"])
    dxm = net_steps_minima(arr["minima_x"], x_start=float(arr["strobe_x"][0]))
    secs = arr["sections"]
    peak1 = abs(cfg.flow.u1)
    peak2 = abs(cfg.flow.U2)
    last = secs[-2:] if len(secs) >= 2 else secs
    T_total = cfg.numerics.periods * cfg.flow.period
    summary = {
        "model": cfg.model,
        "params": cfg.flat(),
        "d0": d0,
        "r0": particle.r0,
        "t_R": t_R,
        "C1": capillary_number(peak1, particle.r0, t_R, w),
        "C2": capillary_number(peak2, particle.r0, t_R, w),
        "chi": d0 / (2 * w),
        "T1_over_tR": cfg.flow.T1 / t_R,
        "dx": dx.tolist(),
        "dx_minima": dxm.tolist(),
        "dx_over_d0": float(dx[-1] / d0) if dx.size else math.nan,
        "dx_minima_over_d0": float(dxm[-1] / d0) if dxm.size else math.nan,
        "minima_t": arr["minima_t"].tolist(),
        "v_over_u": [float(r[5] / r[4]) if np.isfinite(r[4]) else None for r in last],
        "v_mean_over_u": [float(r[6] / r[4]) if np.isfinite(r[4]) else None for r in last],
        "dy": [float(r[7]) for r in last],
        "dy_over_d0": [float(r[7] / d0) for r in last],
        "steps": int(state.steps),
        "rejected_steps": int(state.rejected),
        "rhs_evaluations": int(system.n_eval),
        "fast_forward": {
            "tol": cfg.numerics.fast_forward,
            "skipped_time_fraction": state.skipped_time / T_total,
            "skipped_steps_estimate": state.skipped_steps,
            "skipped_step_fraction": state.skipped_steps / max(1.0, state.skipped_steps + state.steps),
        },
        "wall_s": wall_s,
    }
    return summary
