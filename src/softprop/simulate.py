"""Run one configured Stokesian simulation and summarise it (the JSON contract).

:func:`simulate` is what ``softprop run`` calls: build the particle type, flow
and mobility from a :class:`~softprop.config.RunConfig`, integrate, and return
a summary dict with ``model, params, d0, C1, C2, t_R, dx, dx_minima, dx_over_d0,
v_over_u, dy, steps, wall_s, ...``. With ``out_dir`` it checkpoints after every
period (a killed run resumes where it stopped) and writes the trajectory (HDF5),
the summary (JSON) and a plot of x_c(t).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from softprop.analysis.observables import capillary_number, net_steps_minima, net_steps_stroboscopic
from softprop.config import RunConfig
from softprop.hydro.mobility import Mobility
from softprop.hydro.stokesian import DriverOptions, RunState, StokesianSystem, run
from softprop.io import checkpoint as ckpt_io

ENGINE = "stokesian"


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
    """Hash of the complete resolved parameter set (identifies a run's checkpoint).

    Every parameter counts, ``periods`` included: a rerun with any other value into the same folder is refused
    instead of silently continuing (or overwriting) another run.
    """
    return ckpt_io.config_hash(cfg.flat())


def simulate(cfg: RunConfig, out_dir: str | os.PathLike | None = None, progress=None, resume: bool = True,
             restart: bool = False) -> dict:
    """Run ``cfg`` and return its summary dict (see module docstring).

    Parameters
    ----------
    cfg : RunConfig
    out_dir : path, optional
        Output folder; with it the run checkpoints after every period and resumes from the folder's checkpoint.
    progress : callable(float), optional
    resume : bool
        Resume from a checkpoint of the same configuration in ``out_dir`` (default).
    restart : bool
        Discard any checkpoint in ``out_dir`` (also one of another configuration) and start afresh.

    Raises
    ------
    ParameterError
        ``out_dir`` holds the checkpoint of another configuration (and ``restart`` is false).
    SimulationError
        The run blew up (the last good state is written; see the message).
    """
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

        def parse(a) -> RunState:
            st = RunState.from_arrays(a)
            if st.x.shape != (3, particle.n_beads) or not 0 <= st.period <= cfg.numerics.periods:
                raise ValueError(f"state of shape {st.x.shape} at period {st.period}")
            return st

        state = ckpt_io.load(ckpt, config_hash=h, engine=ENGINE, restart=restart or not resume, parse=parse)

    def on_period(s: RunState):
        if ckpt is not None:
            ckpt_io.save(ckpt, s.to_arrays(), config_hash=h, engine=ENGINE)

    def on_blowup(s: RunState):
        name = "last_good_state.npz" if out is not None else "softprop-last-good-state.npz"
        return ckpt_io.save_last_good(out, name, s.to_arrays(), config_hash=h, engine=ENGINE)

    state = run(system, cfg.numerics.periods, opts, state=state, on_period=on_period, on_blowup=on_blowup,
                progress=progress)
    summary = summarise(cfg, system, state, state.wall_s)
    if out is not None:
        write_outputs(out, cfg, system, state, summary)
    return summary


def write_outputs(out: Path, cfg: RunConfig, system: StokesianSystem, state: RunState, summary: dict) -> None:
    """Trajectory (HDF5), summary (JSON), membrane files and the x_c(t) plot, each written atomically."""
    from softprop.io.hdf5 import write_trajectory
    from softprop.io.summary import write_summary

    write_trajectory(out / "trajectory.h5", state, cfg.flat(), summary)
    write_summary(out / "summary.json", summary)
    if system.particle.faces is not None:
        from softprop.io.vtk import write_membrane_series, write_membrane_vtu

        arr = state.to_arrays()
        write_membrane_vtu(out / "final.vtu", system.particle, state.x)
        write_membrane_series(out / "membrane.pvd", system.particle, arr["snap_t"], arr["snap_x"])
    from softprop.io.plots import plot_centre

    plot_centre(state.to_arrays(), summary, out / "xc.png")


def summarise(cfg: RunConfig, system: StokesianSystem, state: RunState, wall_s: float) -> dict:
    """The summary dict of a finished run (``wall_s``: the run's wall time over every process)."""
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
        "rhs_evaluations": int(state.n_eval),
        "fast_forward": {
            "tol": cfg.numerics.fast_forward,
            "skipped_time_fraction": state.skipped_time / T_total,
            "skipped_steps_estimate": state.skipped_steps,
            "skipped_step_fraction": state.skipped_steps / max(1.0, state.skipped_steps + state.steps),
        },
        "wall_s": wall_s,
    }
    return summary
