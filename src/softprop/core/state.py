"""The state of a run and the book-keeping every engine shares.

:class:`RunState` is everything a run accumulates and everything needed to resume it (checkpointed at every
period end); :class:`LoopOptions` the settings of the loop, :class:`StokesianOptions` those only the Stokesian
engines read and :class:`DriverOptions` the two together; :func:`record_samples`,
:func:`close_section`, :func:`close_period` and :func:`steady_jump` the pieces of the section loop
(:mod:`softprop.core.loop`) that are pure functions of the state.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, fields

import numpy as np


@dataclass
class RunState:
    """Everything a run accumulates; checkpointed at every period end."""

    t: float
    x: np.ndarray
    period: int = 0
    steps: int = 0
    rejected: int = 0
    skipped_time: float = 0.0
    skipped_steps: float = 0.0
    sample_t: list = field(default_factory=list)
    sample_c: list = field(default_factory=list)
    sample_dy: list = field(default_factory=list)
    snap_t: list = field(default_factory=list)
    snap_x: list = field(default_factory=list)
    minima_t: list = field(default_factory=list)
    minima_x: list = field(default_factory=list)
    strobe_x: list = field(default_factory=list)
    sections: list = field(default_factory=list)
    next_sample: int = 0
    wall_s: float = 0.0
    #: the minima detector's last centre-velocity sample (t, v_cx, x_c); empty before the first step
    minima_prev: list = field(default_factory=list)
    #: the adaptive step-size controller's next trial step (nan: none yet)
    h_adapt: float = math.nan
    #: right-hand-side evaluations (Stokesian) over every process that worked on this run
    n_eval: int = 0
    #: the PI drive's integral of the velocity error (lattice runs)
    drive_integral: float = 0.0

    def to_arrays(self) -> dict:
        return {
            "t": self.t, "x": self.x, "period": self.period, "steps": self.steps, "rejected": self.rejected,
            "skipped_time": self.skipped_time, "skipped_steps": self.skipped_steps,
            "sample_t": np.asarray(self.sample_t, float), "sample_c": np.asarray(self.sample_c, float).reshape(-1, 3),
            "sample_dy": np.asarray(self.sample_dy, float),
            "snap_t": np.asarray(self.snap_t, float),
            "snap_x": np.asarray(self.snap_x, float).reshape(-1, 3, self.x.shape[1]),
            "minima_t": np.asarray(self.minima_t, float), "minima_x": np.asarray(self.minima_x, float),
            "strobe_x": np.asarray(self.strobe_x, float),
            "sections": np.asarray(self.sections, float).reshape(-1, 8),
            "next_sample": self.next_sample, "wall_s": self.wall_s,
            "minima_prev": np.asarray(self.minima_prev, float).reshape(-1), "h_adapt": self.h_adapt,
            "n_eval": self.n_eval, "drive_integral": self.drive_integral,
        }

    @classmethod
    def from_arrays(cls, d: dict) -> "RunState":
        s = cls(t=float(d["t"]), x=np.ascontiguousarray(d["x"], float))
        for k in ("period", "steps", "rejected", "next_sample", "n_eval"):
            setattr(s, k, int(d[k]))
        for k in ("skipped_time", "skipped_steps", "wall_s", "h_adapt", "drive_integral"):
            setattr(s, k, float(d[k]))
        mp = np.asarray(d["minima_prev"], float).reshape(-1)
        if mp.size not in (0, 3):
            raise ValueError(f"minima_prev has {mp.size} values, expected 0 or 3")
        s.minima_prev = [float(v) for v in mp]
        s.sample_t = list(np.asarray(d["sample_t"]))
        s.sample_c = [np.asarray(r) for r in np.asarray(d["sample_c"])]
        s.sample_dy = list(np.asarray(d["sample_dy"]))
        s.snap_t = list(np.asarray(d["snap_t"]))
        s.snap_x = [np.asarray(r) for r in np.asarray(d["snap_x"])]
        s.minima_t = list(np.asarray(d["minima_t"]))
        s.minima_x = list(np.asarray(d["minima_x"]))
        s.strobe_x = list(np.asarray(d["strobe_x"]))
        s.sections = [list(r) for r in np.asarray(d["sections"])]
        return s


#: columns of RunState.sections
SECTION_COLUMNS = ("period", "index", "t0", "t1", "amplitude", "v_end", "v_mean", "dy_end")


@dataclass(frozen=True, kw_only=True)
class LoopOptions:
    """The settings of the loop (:func:`softprop.core.loop.run`), the same for every engine (validated by
    softprop.config)."""

    #: the phase fast-forward's tolerance on the skipped displacement, in d0 (0: off)
    fast_forward: float = 0.0
    samples_per_period: int = 400
    snapshot_every: int = 10
    max_steps: int = 100_000_000
    #: steps between the membrane checks (inverted faces, volume); the last checked state is the last good one
    check_every: int = 50


@dataclass(frozen=True, kw_only=True)
class StokesianOptions:
    """The settings only the Stokesian engines read (:class:`softprop.engines.stokes.StokesianEngine`)."""

    integrator: str = "euler"
    dt: float = 1e-3
    rtol: float = 1e-7
    #: a step whose beads spread beyond this many d0 from their centre stops the run
    blowup_factor: float = 1e3


@dataclass(frozen=True, kw_only=True)
class DriverOptions(StokesianOptions, LoopOptions):
    """The options of a Stokesian run in one: the loop's (:attr:`loop`) and the engine's (:attr:`stokesian`).

    The loop reads only the :class:`LoopOptions` fields; engines of other kinds take a :class:`LoopOptions`."""

    @property
    def loop(self) -> LoopOptions:
        return LoopOptions(**{f.name: getattr(self, f.name) for f in fields(LoopOptions)})

    @property
    def stokesian(self) -> StokesianOptions:
        return StokesianOptions(**{f.name: getattr(self, f.name) for f in fields(StokesianOptions)})


def record_samples(state, opts, T, t0, x0, t1, x1):
    """Record centre samples (and snapshots) on the uniform grid inside (t0, t1]."""
    dts = T / opts.samples_per_period
    while True:
        ts = state.next_sample * dts
        if ts > t1 * (1 + 1e-13) + 1e-300:
            break
        if ts < t0 - 1e-12 * max(1.0, abs(t0)):
            state.next_sample += 1
            continue
        w = 0.0 if t1 == t0 else (ts - t0) / (t1 - t0)
        xs = (1.0 - w) * x0 + w * x1
        state.sample_t.append(ts)
        state.sample_c.append(xs.mean(axis=1))
        state.sample_dy.append(float(xs[1].max() - xs[1].min()))
        if state.next_sample % opts.snapshot_every == 0:
            state.snap_t.append(ts)
            state.snap_x.append(xs.copy())
        state.next_sample += 1


def close_section(state, p, sec, ts, te, x, x_sec0, v_end) -> None:
    """Append the section record (columns SECTION_COLUMNS)."""
    amp = np.nan if sec.amplitude is None else sec.amplitude
    state.sections.append([p, sec.index, ts, te, amp, v_end, (float(x[0].mean()) - x_sec0) / (te - ts),
                           float(x[1].max() - x[1].min())])


def close_period(state, p, x, wall0, on_period, minima_prev) -> float:
    """Book-keeping after period p (stroboscopic sample, the minima detector's last sample ``minima_prev``,
    wall time, checkpoint); returns the new wall mark."""
    state.period = p + 1
    state.minima_prev = list(minima_prev) if minima_prev is not None else []
    state.strobe_x.append(float(x[0].mean()))
    state.wall_s += time.perf_counter() - wall0
    if on_period is not None:
        on_period(state)
    return time.perf_counter()


def steady_jump(v3, T_skip, dt_s, tol_len):
    """Displacement over the skipped time T_skip, or None if not yet steady enough.

    v3: centre velocities (3,) at three times spaced dt_s. With differences d1 = v1 - v0, d2 = v2 - v1 and
    ratio q = d2/d1 (|q| < 1 for a decaying transient), the velocity still changes by about
    |d2| |q|/(1 - |q|); that times T_skip must be below tol_len. The jump uses the Aitken-extrapolated steady
    velocity plus the remaining transient displacement (v2 - v_inf) tau, tau = -dt_s / ln|q|.
    """
    v0, v1, v2 = v3
    d1 = v1 - v0
    d2 = v2 - v1
    disp = np.empty(3)
    for c in range(3):
        if d2[c] == 0.0:
            disp[c] = v2[c] * T_skip
            continue
        if d1[c] == 0.0:
            return None
        q = d2[c] / d1[c]
        if not abs(q) < 0.95:
            return None
        rest = abs(d2[c]) * abs(q) / (1.0 - abs(q))
        if rest * T_skip > tol_len:
            return None
        v_inf = v2[c] + d2[c] * q / (1.0 - q)
        tau = -dt_s / np.log(abs(q)) if q > 0 else 0.0
        disp[c] = v_inf * T_skip + (v2[c] - v_inf) * tau * (1.0 - np.exp(-T_skip / tau) if tau > 0 else 0.0)
    return disp
